"""``python -m mrnav_controller.train``, the documented command: it runs :mod:`mrnav_controller.training.train`."""
import sys

from mrnav_controller.training.train import main

if __name__ == "__main__":
    sys.exit(main())
