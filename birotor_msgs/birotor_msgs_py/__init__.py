"""Python helpers for the birotor interfaces (as sensor_msgs_py is for sensor_msgs).

The topic names and QoS profiles are part of the interface contract, so they live here,
next to the messages, and every node imports them instead of spelling them again
(docs/conventions.md lists them). `node_support` holds the node plumbing the packages share:
parameter tables with descriptors and validation, and the Jazzy `main()`.
"""
