import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'rov_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'config'), glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='ROV DP developers',
    maintainer_email='dev@rov-dp.example',
    description='Simulated Argus Mini-like ROV: paper 4-DOF control plant model, thrusters, DVL/USBL/depth/compass models, /clock lockstep.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_node = rov_sim.sim_node:main'
        ],
    },
)
