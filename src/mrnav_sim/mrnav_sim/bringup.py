"""``python -m mrnav_sim.bringup``, the documented command: it runs :mod:`mrnav_sim.launch.bringup`."""
import sys

from mrnav_sim.launch.bringup import main

if __name__ == "__main__":
    sys.exit(main())
