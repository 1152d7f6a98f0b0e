# ROS 2 parameters of sim_node (see mrnav_sim/sim_config.py for every parameter, its unit and meaning).
/**:
  ros__parameters:
    mode: lockstep            # lockstep | realtime
    command_deadline: 0.5     # [s wall] lockstep wait for a robot's command before counting a miss
    lockstep_wait_limit: 30.0 # [s wall] ...unless its controller is still on the graph: then wait up to this
    watchdog_timeout: 0.5     # [s sim] stop a robot without commands for this long
    realtime_factor: 1.0      # realtime mode: sim seconds per wall second
    status_every: 10          # publish /mrnav/sim_status every N steps
    parked_realtime: false    # lockstep: step at the realtime pace while every robot commands zero (bringup --serve: true)
