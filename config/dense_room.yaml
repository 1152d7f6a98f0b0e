# 24 robots with random starts and goals among 8 obstacles in a 10 m x 10 m room (seed 7).
name: dense-room
workspace: {xmin: 0.0, ymin: 0.0, xmax: 10.0, ymax: 10.0}
sample_time: 0.1
robot: {radius: 0.15, wheel_radius: 0.075, wheel_base: 0.2, max_wheel_speed: 1.0}
clearance: 0.05
nominal_speed: 0.15
obstacles:
- type: polygon
  vertices:
  - [7.609, 7.455]
  - [8.013, 6.446]
  - [8.65, 6.959]
  - [7.883, 7.58]
- type: polygon
  vertices:
  - [4.675, 5.03]
  - [5.154, 4.931]
  - [5.781, 5.322]
  - [5.417, 5.364]
- type: rectangle
  min: [4.3, 4.145]
  max: [5.908, 5.382]
- type: circle
  center: [5.099, 4.978]
  radius: 0.427
- type: polygon
  vertices:
  - [2.486, 6.731]
  - [3.737, 6.365]
  - [2.986, 6.779]
- type: polygon
  vertices:
  - [4.328, 7.394]
  - [4.681, 6.964]
  - [5.039, 6.866]
  - [5.382, 7.102]
  - [5.563, 7.751]
- type: rectangle
  min: [3.563, 7.748]
  max: [4.75, 8.954]
- type: polygon
  vertices:
  - [5.325, 6.685]
  - [5.555, 6.397]
  - [6.848, 6.054]
  - [6.614, 6.686]
  - [6.026, 7.152]
robots:
- name: robot1
  start: [9.449, 9.039]
  goal: [5.697, 1.455]
- name: robot2
  start: [1.925, 9.279]
  goal: [8.841, 6.416]
- name: robot3
  start: [5.697, 3.763]
  goal: [0.381, 8.762]
- name: robot4
  start: [3.222, 7.513]
  goal: [0.304, 1.229]
- name: robot5
  start: [9.671, 6.578]
  goal: [3.554, 5.191]
- name: robot6
  start: [7.652, 9.092]
  goal: [8.105, 1.368]
- name: robot7
  start: [7.93, 5.13]
  goal: [1.985, 3.631]
- name: robot8
  start: [9.481, 5.733]
  goal: [3.401, 2.715]
- name: robot9
  start: [9.52, 4.445]
  goal: [5.212, 8.965]
- name: robot10
  start: [7.428, 5.807]
  goal: [0.687, 4.3]
- name: robot11
  start: [2.51, 8.06]
  goal: [2.029, 0.507]
- name: robot12
  start: [3.067, 9.614]
  goal: [7.3, 1.132]
- name: robot13
  start: [9.134, 8.02]
  goal: [9.156, 0.467]
- name: robot14
  start: [2.528, 2.486]
  goal: [7.975, 3.137]
- name: robot15
  start: [1.291, 7.669]
  goal: [8.826, 1.973]
- name: robot16
  start: [8.239, 8.035]
  goal: [6.508, 2.147]
- name: robot17
  start: [4.565, 6.572]
  goal: [1.311, 1.332]
- name: robot18
  start: [6.742, 3.707]
  goal: [0.642, 5.188]
- name: robot19
  start: [2.662, 5.361]
  goal: [7.771, 3.95]
- name: robot20
  start: [3.782, 4.198]
  goal: [7.127, 8.253]
- name: robot21
  start: [4.734, 0.326]
  goal: [1.837, 6.699]
- name: robot22
  start: [6.285, 5.362]
  goal: [0.405, 3.154]
- name: robot23
  start: [6.0, 0.664]
  goal: [6.815, 7.357]
- name: robot24
  start: [3.016, 1.676]
  goal: [0.916, 9.654]
