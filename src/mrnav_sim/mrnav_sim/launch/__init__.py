"""The launcher: ``bringup``, one mission run, its processes, monitor, metrics and figures."""
