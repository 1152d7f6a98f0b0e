"""``python -m mrnav_sim.inspect``: see :mod:`mrnav_sim.inspect.cli`."""
import sys

from mrnav_sim.inspect.cli import main

sys.exit(main())
