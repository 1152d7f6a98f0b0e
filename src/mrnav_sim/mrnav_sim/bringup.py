"""``python -m mrnav_sim.bringup``, the documented command: it runs :mod:`mrnav_sim.launch.bringup`."""
from mrnav_sim.launch.bringup import cli

if __name__ == "__main__":
    cli()
