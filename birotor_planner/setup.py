from glob import glob

from setuptools import find_packages, setup

package_name = 'birotor_planner'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'benchmark']),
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
        'Emergency-landing trajectories planned from the state at the failure, and the '
        'setpoint publisher.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'planner = birotor_planner.planner_node:main',
        ],
    },
)
