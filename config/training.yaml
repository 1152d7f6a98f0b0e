# Training of the shipped MERNN model (src/mrnav_controller/models/mernn_default.json):
#   python -m mrnav_controller.train --config config/training.yaml \
#       --out src/mrnav_controller/models/mernn_default.json
# Units: m, s, rad, m/s. Every key is optional (defaults in mrnav_controller.training_config).
seed: 1
sample_time: 0.1                      # T [s], the paper's
robot: {wheel_base: 0.2, wheel_radius: 0.075, max_wheel_speed: 1.0, radius: 0.15}

network:
  layout: ik_errors                   # paper | ik | ik_errors (mrnav_controller.features); ik_errors
                                      # measured best on the held-out references (ik is a close second)
  hidden: 15                          # hidden = context units (paper: 15)
  alpha: 0.5                          # context self-feedback gain, Eq. 8 (fixed)
  beta: 0.5                           # hidden-to-context gain, Eq. 8 (fixed)
  error_scale_m: 0.05                 # ex, ey normalisation [m]
  error_scale_rad: 0.5                # e_theta normalisation [rad]
  input_clip: 5.0                     # clip of normalised inputs

teacher:                              # inverse kinematics feedforward + point-offset feedback
  gain: 4.0                           # error decay rate [1/s] (2.0 before the actuator predictor: measured
                                      # under the realistic profile, 4.0 behind the predictor halves the error)
  lookahead: 0.1                      # controlled point ahead of the axle [m]

dataset:                              # random smooth references, never the paper's Eqs. 14-18
  n_paths: 1000                       # split half learning, half testing
  steps: 150                          # 15 s per path
  speed_min: 0.03
  speed_max: 0.7
  curvature_min: 0.05                 # per-path curvature bound drawn log-uniform [1/m]
  curvature_max: 3.0
  knot_spacing: 3.0                   # [s]
  wheel_speed_margin: 0.9             # references keep wheels under 0.9 * max_wheel_speed
  from_rest_fraction: 0.3
  graph_fraction: 0.3                 # share of y = f(x) paths sampled at uniform x
  offset_small_xy: 0.01               # start perturbation sigma [m]
  offset_small_yaw: 0.02              # [rad]
  offset_large_xy: 0.15               # uniform bound [m]
  offset_large_yaw: 0.35              # [rad]
  offset_fractions: [0.2, 0.4, 0.4]   # none / small / large
  wheel_noise_max: 0.07               # per-path wheel noise fraction drawn in [0, this]
  planner_maps: 60                    # QOPSO references (mrnav_planner) on random maps, cut in windows
  planner_seed_base: 500000           # map seeds: base + 1000 * seed + i
  stop_and_go_fraction: 0.25          # share of paths re-timed with waits and abrupt speed changes
  stop_wait_s: [0.5, 3.0]             # wait length [s]
  stop_speed_factor: [0.3, 1.0]       # pace of a stretch relative to the original path

training:
  epochs: 400
  batch_size: 32                      # paths per Adam step
  lr: 0.01
  lr_final: 0.0003                    # cosine decay
  eps: 0.0001                         # smoothing of Eq. 12's norm [m/s]
  lbfgs_iterations: 500               # full-batch polish after Adam
  eval_every: 1

dagger:                               # data aggregation: the network drives, the teacher labels
  rounds: 3
  paths: 400                          # new references per round (split half/half too)
  epochs: 80
  lr_factor: 0.3

randomisation:                        # domain randomisation (mrnav_controller.randomisation), per path;
                                      # --no-randomisation sets fraction 0 (the clean-trained model)
  fraction: 0.7                       # share of paths with disturbances (the rest: ideal robot)
  time_constant_s: [0.0, 0.15]        # actuator lag [s]
  accel_limit_mps2: [1.0, 4.0]        # wheel acceleration limit [m/s^2] ...
  accel_limit_fraction: 0.3           # ... on this share of the disturbed paths
  wheel_noise: [0.0, 0.07]            # multiplicative wheel noise sigma
  slip_bias: 0.03                     # constant bias per wheel in [-this, this]
  latency_steps_max: 2                # command latency 0, 1 or 2 steps
  drop_probability_max: 0.03          # command drop probability in [0, this]
  odom_noise_position_m: 0.003        # odometry white noise sigma in [0, this] [m]
  odom_noise_yaw_rad: 0.003           # [rad]
  predictor: true                     # drive disturbed paths through the actuator predictor (control/predictor.py)

evaluation:                           # held-out closed-loop check written to the report
  paths: 40
  offset: [0.1, -0.1, 0.2]
  wheel_noise: 0.05
