# rosdep keys that the workspace's package.xml files use and rosdistro does not define: each
# installs from PyPI the package requirements-py.txt pins. Register this file once on a
# machine with ROS 2 and rosdep (docs/ros2_on_pip.md, 'On an apt install of Jazzy'):
#   echo "yaml file://$PWD/ros_ws/rosdep.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-birotor.list
#   rosdep update
python3-mcap-pip:
  debian: {pip: {packages: [mcap]}}
  ubuntu: {pip: {packages: [mcap]}}
python3-pyarrow-pip:
  debian: {pip: {packages: [pyarrow]}}
  ubuntu: {pip: {packages: [pyarrow]}}
python3-distributed-pip:
  debian: {pip: {packages: [dask, distributed]}}
  ubuntu: {pip: {packages: [dask, distributed]}}
python3-foxglove-sdk-pip:
  debian: {pip: {packages: [foxglove-sdk]}}
  ubuntu: {pip: {packages: [foxglove-sdk]}}
