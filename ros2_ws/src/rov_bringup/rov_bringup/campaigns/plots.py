"""Summary plots of a campaign's results table (matplotlib, Agg)."""

import math

METRICS = (
    ('ne_mean_m', 'mean N-E error (m)'),
    ('down_rms_m', 'depth error rms (m)'),
    ('heading_rms_deg', 'heading error rms (deg)'),
    ('thrust_usage', 'thrust usage (mean |tau| / max)'),
)


def _group(row):
    a = [row.get('arg_scenario'), row.get('arg_controller') or 'default']
    for k in ('arg_params', 'arg_vehicle'):
        if row.get(k) not in (None, '', 'default', 'nominal'):
            a.append(row[k])
    return '\n'.join(str(x) for x in a)


def summary(rows, path, title='campaign'):
    """Box plots of the four metrics per group (scenario, controller, params, vehicle) and the
    histogram of run wall times; failed runs are counted in the title."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.get('status') == 'ok']
    groups = sorted({_group(r) for r in ok})
    fig, axs = plt.subplots(1, 5, figsize=(4 + 2.2 * 5 + 0.6 * len(groups), 4.5))
    for ax, (k, label) in zip(axs, METRICS):
        data = [
            [
                r[k]
                for r in ok
                if _group(r) == g and isinstance(r.get(k), (int, float)) and math.isfinite(r[k])
            ]
            for g in groups
        ]
        if any(data):
            ax.boxplot([d or [float('nan')] for d in data])
            ax.set_xticks(range(1, len(groups) + 1), groups, rotation=60, fontsize=6)
        ax.set_title(label, fontsize=9)
    walls = [r['run_wall_s'] for r in rows if isinstance(r.get('run_wall_s'), (int, float))]
    axs[-1].hist(walls, bins=20)
    axs[-1].set_title('run wall time (s)', fontsize=9)
    nf = len(rows) - len(ok)
    fig.suptitle(f'{title}: {len(rows)} runs, {nf} failed', fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
