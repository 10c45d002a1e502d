"""What the birotor nodes are built with, apart from their messages.

* ``parameters``: the parameter tables (ROS-free): one row per parameter, validated once;
* ``validation``: the checks the cores' configuration dataclasses share (ROS-free);
* ``shared_parameters``: the rows several nodes must agree on (``vehicle.*``,
  ``lookahead_periods``);
* ``node_support``: declaring a table on a node, the Jazzy ``main()`` (``spin_node``,
  ``spin_nodes``), service calls, stamp checks, per-callback profiling;
* ``processes``: a node executable as a child process (the launcher and the tests);
* ``executor``: a single-threaded executor that builds its wait list once;
* ``wire``: a CDR codec for raw subscriptions and pre-serialized publishing;
* ``stamps``: builtin_interfaces/Time arithmetic on the nanosecond grid;
* ``jit``: numba compilation of the cores' per-period kernels, plain Python without it.

The messages and what is about them (topic names, QoS, conversions) are in birotor_msgs and
birotor_msgs_py; this package knows none of them.
"""
