"""Where a package's config files are, from the source tree or a colcon install."""

import os


def find_config(package: str, filename: str) -> str:
    """Path of a config file of ``package``.

    Run from the source tree (``scripts/``, the tests, the editable install of the bootstrap),
    the source tree's ``<package>/config`` is used, so an edited YAML takes effect at once; an
    installed package (colcon) finds its share directory through the ament index."""
    here = os.path.dirname(os.path.abspath(__file__))
    pkg_root = os.path.dirname(here)  # ros2_ws/src/rov_msgs_py, if source
    if os.path.exists(os.path.join(pkg_root, 'package.xml')):
        p = os.path.join(os.path.dirname(pkg_root), package, 'config', filename)
        if os.path.exists(p):
            return p
    try:
        from ament_index_python.packages import get_package_share_directory

        p = os.path.join(get_package_share_directory(package), 'config', filename)
        if os.path.exists(p):
            return p
    except Exception:  # noqa: BLE001  (not installed / AMENT_PREFIX_PATH unset)
        pass
    raise FileNotFoundError(f'config {filename} of package {package} not found')


def packaged_config(filename: str) -> str:
    """rov_msgs_py's own config file: the source tree's, else the installed share directory's
    (a colcon install has no config/ beside its site-packages); the source path when neither
    exists, so that the error names it."""
    src = os.path.join(
        os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'config', filename
    )
    if os.path.exists(src):
        return src
    try:
        return find_config('rov_msgs_py', filename)
    except FileNotFoundError:
        return src
