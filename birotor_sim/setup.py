from glob import glob

from setuptools import find_packages, setup

package_name = 'birotor_sim'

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
        'Vehicle dynamics simulator of a quadrotor/birotor (the full model of Lippiello '
        'et al. 2014): physics, motor faults, ground, sensors, /clock.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'simulator = birotor_sim.sim_node:main',
        ],
    },
)
