# ROS 2 parameters of planner_node (schema, units and validation: mrnav_planner.config.PlannerNodeConfig).
# The launcher adds scenario, report_file and seed on the command line.
/**:
  ros__parameters:
    qo_radius_step: 0.1       # [m] radial step between quarter orbits
    pso_inertia: 0.751        # w of Eq. 4 (paper Table 2)
    pso_c1: 1.75              # c1 of Eq. 4
    pso_c2: 1.75              # c2 of Eq. 4
    pso_particles: 30
    pso_max_iterations: 50    # paper: 50
    smoothing: spline         # spline | polynomial (the paper's y(x) fits, where the path is a function of x)
    ramp_time: 1.0            # [s] raised-cosine speed ramps at start and stop
    max_wheel_acceleration: 0.5  # [m/s^2] tight turns driven slower where a wheel would accelerate faster (0: no limit)
    turn_threshold: 0.5       # [rad] turn in place first when the start yaw is this far off the path
    start_along_heading: true # under turn_threshold: leave along the robot's heading, bending onto the path
    turn_rate: 1.0            # [rad/s] peak turn rate of a turn in place (start and goal yaw)
    delay_step: 0.5           # [s] start-delay increment when timed paths conflict
    solo_workers: 1           # forked processes for the robots' solo paths (0: os.cpu_count()); 1 in the node
    search_workers: 0         # processes of the fleet's neighbourhood search (0: os.cpu_count(); 1: nothing forked); the same plan for any count
