# The realistic profile plus drifting, noisy odometry corrected by a localisation fix every 5 s
# (the issue's example values).
disturbances:
  seed: 7
  actuator_time_constant_s: 0.1
  wheel_noise: 0.05
  wheel_slip_bias: [0.02, -0.02]
  command_latency_steps: 1
  command_drop_probability: 0.01
  odom_drift: {position_m_per_sqrt_s: 0.002, yaw_rad_per_sqrt_s: 0.001}
  odom_noise: {position_m: 0.002, yaw_rad: 0.002}
  correction_period_s: 5.0
