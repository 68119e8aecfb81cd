# ament_python package: the metadata, data files and entry points are in setup.cfg.
from setuptools import setup

setup()
