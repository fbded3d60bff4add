"""ROS message shapes without ROS (DESIGN.md §6, §9).

One module per ROS package (``std_msgs``, ``geometry_msgs``, ``sensor_msgs``, ``nav_msgs``, ``diagnostic_msgs``,
``visualization_msgs``, ``builtin_interfaces``): ``@final`` (XCDR1, keyless) cyclonedds IdlStructs with the exact
field layout of the Jazzy message and its DDS type name ``pkg::msg::dds_::Type_``. Their ``serialize()`` gives
the CDR bytes ROS 2 puts on the wire and in bags (checked against ``rosbags`` in ``test/test_msg_adapters.py``).
:mod:`msg_adapters.conversions` holds the conversions between these messages and the simulator's numpy state.
"""
