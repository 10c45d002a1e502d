from setuptools import find_packages, setup

package_name = 'birotor_node_kit'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='birotor maintainers',
    maintainer_email='maintainers@birotor-project.org',
    description=(
        'What the birotor nodes are built with: parameter tables with descriptors and '
        'validation, the Jazzy main() and its spinning, a static single-threaded executor, a '
        'CDR codec for raw subscriptions, time stamps, per-callback profiling.'
    ),
    license='Apache-2.0',
)
