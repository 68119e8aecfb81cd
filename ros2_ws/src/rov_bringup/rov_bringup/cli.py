"""The command-line conventions of the launcher and of scripts/*.py: one option name per thing,
and the choices from the code's own registries.

Every command line has ``parse_args(argv=None)`` (its parser, built there, plus the checks) and
``main(argv=None) -> int``, and ends with ``sys.exit(main())``. Shared options:

* ``--json FILE``: the machine-readable result (a JSON file);
* ``--out DIR``: where the result files go;
* ``--jobs N``: parallel runs or processes;
* ``--seed N``: the (first) random seed;
* ``--duration S``: simulated seconds;
* ``--controller NAME``, ``--noise PROFILE``, ``--plant NAME``, ``--scenario NAME``: choices
  from rov_dp_controller.laws.law_names(), rov_sim.sensors.PROFILES, rov_sim.plants.PLANTS and
  rov_bringup.mission.SCENARIOS.
"""

import argparse
import os


def parser(doc: str, **kwargs) -> argparse.ArgumentParser:
    """A parser described by the first paragraph of a script's docstring."""
    kwargs.setdefault('description', doc.split('\n\n')[0])
    return argparse.ArgumentParser(**kwargs)


def controllers():
    from rov_dp_controller.laws import law_names

    return tuple(law_names())


def noise_profiles():
    from rov_sim.sensors import PROFILES

    return tuple(PROFILES)


def plants():
    from rov_sim.plants import PLANTS

    return tuple(PLANTS)


def scenarios():
    from rov_bringup.mission import SCENARIOS

    return tuple(sorted(SCENARIOS))


def add_json(ap, default=None, help='write the results to this JSON file'):
    ap.add_argument('--json', metavar='FILE', default=default, help=help)


def add_out(ap, default, help='directory of the result files', root=None):
    ap.add_argument(
        '--out',
        metavar='DIR',
        default=default,
        help=f'{help} (default {os.path.relpath(default, root or os.getcwd())})',
    )


def add_jobs(ap, default, help='parallel runs'):
    ap.add_argument(
        '--jobs', metavar='N', type=int, default=default, help=f'{help} (default {default})'
    )


def add_seed(ap, default, help='random seed'):
    ap.add_argument(
        '--seed', metavar='N', type=int, default=default, help=f'{help} (default {default})'
    )


def add_duration(ap, default, help='simulated seconds', aliases=()):
    ap.add_argument(
        '--duration',
        *aliases,
        metavar='S',
        type=float,
        default=default,
        help=help if default is None else f'{help} (default {default:g})',
    )


def _add_choice(ap, option, metavar, names, default, help, show_default=False):
    """An option naming one of `names`, which the help lists (and the default, if asked)."""
    shown = f' (default {default})' if show_default and default is not None else ''
    ap.add_argument(
        option,
        metavar=metavar,
        default=default,
        choices=names,
        help=f'{help}: {" | ".join(names)}{shown}',
    )


def add_noise(ap, default, help='sensor noise profile'):
    _add_choice(ap, '--noise', 'PROFILE', noise_profiles(), default, help, show_default=True)


def add_plant(ap, default=None, help='simulator plant'):
    _add_choice(ap, '--plant', 'NAME', plants(), default, help)


def add_controller(ap, default=None, help='controller law'):
    _add_choice(ap, '--controller', 'NAME', controllers(), default, help)


def check_jobs(ap, a):
    if getattr(a, 'jobs', 1) is not None and a.jobs < 1:
        ap.error('--jobs must be >= 1')


def check_duration(ap, a, allow_zero=True):
    d = getattr(a, 'duration', None)
    if d is not None and (d < 0 or (d == 0 and not allow_zero)):
        ap.error('--duration must be ' + ('>= 0' if allow_zero else '> 0'))


def add_engine(ap, default='headless', help='how the runs go'):
    """``--engine {graph,headless}``: the runs on the ROS 2 graph or on the headless twin (the
    same cores without rclpy, equal to the graph: docs/results/twin.md). A case the twin cannot
    show runs on the graph whatever this says (:func:`rov_bringup.engines.case_engine`)."""
    from rov_bringup.runs import ENGINES

    shown = default if isinstance(default, str) and default in ENGINES else None
    ap.add_argument(
        '--engine',
        choices=ENGINES,
        default=default,
        help=f'{help}: headless (the cores without rclpy, equal to the graph) or graph (the ROS 2 '
        'nodes, to validate); cases only the graph can show run on it'
        + (f' (default {shown})' if shown else ''),
    )
