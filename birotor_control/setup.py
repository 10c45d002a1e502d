from glob import glob

from setuptools import find_packages, setup

package_name = 'birotor_control'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='birotor maintainers',
    maintainer_email='maintainers@birotor-project.org',
    description=(
        'Flight software: the birotor emergency controller (backstepping, Lippiello et '
        'al. 2014), the nominal four-rotor controller, and the fault injector / mode '
        'manager.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'controller = birotor_control.controller_node:main',
            'mode_manager = birotor_control.mode_manager_node:main',
        ],
    },
)
