# ROS parameters of mrnav_controller's controller_node (one node per robot, run in the robot's
# namespace, e.g. `controller_node --ros-args -r __ns:=/robot1 --params-file config/controller.yaml
# -p use_sim_time:=true`; by hand: docs/graph.md, "Running the nodes by hand").
# Schema, units and validation: mrnav_controller.controller_config.ControllerConfig.
/**:
  ros__parameters:
    model_file: ""            # MERNN model; "" = the shipped src/mrnav_controller/models/mernn_default.json
    robot_name: ""            # "" = the namespace (frame <robot>/base_link)
    controller: mernn         # mernn | kanayama | feedforward
    goal_tolerance: 0.02      # [m] stop and report GOAL_REACHED within this distance of the goal
    heading_tolerance: 0.02   # [rad] and, after a final turn in place (goal yaw), within this of the goal yaw
    scenario: ""              # scenario YAML for robot parameters and sample time; "" = paper robot, T = 0.1 s
    actuator_predictor: true  # mernn: compensate the scenario's actuator lag and latency (disturbances section)
    retime_distance: 0.3      # [m] re-time the rest of the reference when this far behind (resume)
    fault_distance: 1.0       # [m] stop (FAULT) a robot this far off its path or, after the reference, from its goal
    homing_speed: 0.15        # [m/s] speed limit while homing after the reference's end
    status_period: 1.0        # [s] of simulated time between controller_status messages
    status_wall_period: 0.25  # [s] of wall time at least from a status to the next periodic one; 0 = no such floor
    status_wall_rate: 40.0    # [1/s] most periodic statuses per wall second of all controllers in one process; 0 = no limit
    inject_fault_at: -1.0     # [s] tests only: raise in the odometry callback from this simulated time; < 0: never
