# A quick check that training runs on this machine: about 10 s on 2 cores, and the model it writes tracks the
# held-out references within about 0.4 cm (the shipped model: hundredths of a centimetre):
#   python -m mrnav_controller.train --config config/training_quick.yaml --out /tmp/quick_model.json
# The shipped model is trained with config/training.yaml (12 to 15 minutes). Every key not given here takes the
# default of mrnav_controller.training_config, as in training.yaml; units: m, s, rad, m/s.
seed: 1
sample_time: 0.1
robot: {wheel_base: 0.2, wheel_radius: 0.075, max_wheel_speed: 1.0, radius: 0.15}
network: {layout: ik_errors, hidden: 15}
dataset: {n_paths: 300, steps: 150, planner_maps: 10}
training: {epochs: 80, batch_size: 32, lbfgs_iterations: 100}
dagger: {rounds: 1, paths: 100, epochs: 20}
evaluation: {paths: 10}
