import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'rov_bridge'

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
    description='Bridge node to a physical Argus-style ROV (in place of the sim node) and its '
                'pure protocol modules (NMEA, Water Linked DVL, IMC, PWM, Bar30).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'bridge_node = rov_bridge.bridge_node:main',
            'bridge_replay = rov_bridge.replay:main',
            'bridgectl = rov_bridge.bridgectl:main',
            'fake_rov = rov_bridge.fake_rov:main',
        ],
    },
)
