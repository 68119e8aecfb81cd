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
    description='Pure protocol modules (NMEA, Water Linked DVL, IMC, PWM, Bar30) for a bridge '
                'to a physical Argus-style ROV.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [],
    },
)
