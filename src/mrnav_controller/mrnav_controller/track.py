"""``python -m mrnav_controller.track``, the documented command: it runs :mod:`mrnav_controller.evaluation.track`."""
import sys

from mrnav_controller.evaluation.track import main

if __name__ == "__main__":
    sys.exit(main())
