"""The ROS 2 side of drill_sim: ``sim_node``, a thin adapter that puts a
:class:`~drill_sim.stepping.simulator.Simulator` on ROS topics, services and parameters.

Everything here imports rclpy; nothing below :mod:`drill_sim.ros` does, so the simulator,
the recorder and the CLI keep working without a ROS client library.
"""
