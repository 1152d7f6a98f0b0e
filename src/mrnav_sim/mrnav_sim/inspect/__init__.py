"""Topic and service inspection without ros2cli: ``python -m mrnav_sim.inspect topic list|echo|hz|info``,
``node list`` and ``service list|call``."""
