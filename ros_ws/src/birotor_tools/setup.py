from glob import glob

from setuptools import find_packages, setup

package_name = 'birotor_tools'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'benchmark']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        # Shipped scenarios and the Foxglove layout, so that they are found by name from any
        # directory (ros2 run birotor_tools scenario demo_inflight_failure).
        ('share/' + package_name + '/scenarios', glob('../../scenarios/*.yaml')),
        ('share/' + package_name + '/scenarios/studies', glob('../../scenarios/studies/*.yaml')),
        ('share/' + package_name + '/foxglove', glob('../../foxglove/*.json')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='birotor maintainers',
    maintainer_email='maintainers@birotor-project.org',
    description=(
        'Workspace tools: MCAP recorder and player in the rosbag2 layout, scenario '
        'launcher, report, campaigns (many runs on a process pool or Dask), and a minimal ros2 '
        'command for environments without ros2cli.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'record = birotor_tools.record_node:main',
            'play = birotor_tools.play_node:main',
            'report = birotor_tools.report:main',
            'scenario = birotor_tools.launcher:main',
            'container = birotor_tools.container:main',
            'campaign = birotor_tools.campaign:main',
            'bag_recover = birotor_tools.bag_recover:main',
        ],
    },
)
