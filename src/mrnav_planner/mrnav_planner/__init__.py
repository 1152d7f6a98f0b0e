"""QOPSO path planner (quarter orbits + particle swarm optimisation): library, plan command and planner node."""
