# The "realistic" disturbance profile of the benchmarks and of the whole-graph realistic test: 5 % wheel
# noise, 2 % wheel slip bias (opposite signs: the robot pulls to one side), 0.1 s actuator lag, one step of
# command latency, 1 % dropped commands; odometry exact. Use it as a scenario's section, with
# `python -m mrnav_controller.track --disturbances config/disturbances/realistic.yaml`, or with
# `python -m mrnav_sim.bringup --disturbances config/disturbances/realistic.yaml`.
disturbances:
  seed: 7
  actuator_time_constant_s: 0.1
  wheel_noise: 0.05
  wheel_slip_bias: [0.02, -0.02]
  command_latency_steps: 1
  command_drop_probability: 0.01
