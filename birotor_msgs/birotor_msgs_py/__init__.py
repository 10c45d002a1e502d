"""Python helpers about the birotor interfaces (as sensor_msgs_py is for sensor_msgs).

The topic names and QoS profiles are part of the interface contract, so they live here,
next to the messages, and every node imports them instead of spelling them again
(docs/conventions.md lists them): ``topics``. ``samples`` holds what the flight software
reads from the messages (ROS-free), ``conversions`` reads and writes the messages and their
CDR bytes. The node plumbing (parameters, spinning, executor, codec) is in birotor_node_kit.
"""
