"""``python -m mrnav_sim.report``, the documented command: it runs :mod:`mrnav_sim.record.report`."""
import sys

from mrnav_sim.record.report import main

if __name__ == "__main__":
    sys.exit(main())
