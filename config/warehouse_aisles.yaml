# A small warehouse: four shelf rows make three aisles (1.2 m, 1.0 m and 1.4 m wide) between two 2 m
# cross-aisles, with a column in the right one. Ten robots drive between the aisle ends, both ways
# through every aisle, the four in the corners to the opposite corners (each one's goal another's start).
# Robots that meet head-on in an aisle pass each other in lanes beside their paths (planner parameter
# lane_late) instead of one waiting at the aisle's end. Plan: python -m mrnav_planner.plan --scenario
# config/warehouse_aisles.yaml --out paths.json --fleet-plot fleet.png; drive: bringup --scenario ...
name: warehouse-aisles
workspace: {xmin: 0.0, ymin: 0.0, xmax: 12.0, ymax: 7.0}
clearance: 0.05
nominal_speed: 0.25
obstacles:
  - {type: rectangle, min: [2.0, 0.0], max: [10.0, 1.0]}   # shelf row A (against the wall)
  - {type: rectangle, min: [2.0, 2.2], max: [10.0, 3.0]}   # shelf row B (aisle 1: y 1.0 to 2.2, 1.2 m)
  - {type: rectangle, min: [2.0, 4.0], max: [10.0, 4.8]}   # shelf row C (aisle 2: y 3.0 to 4.0, 1.0 m)
  - {type: rectangle, min: [2.0, 6.2], max: [10.0, 7.0]}   # shelf row D (aisle 3: y 4.8 to 6.2, 1.4 m)
  - {type: circle, center: [11.0, 3.5], radius: 0.25}      # a column in the right cross-aisle
robots:
  - {name: r01, start: [1.0, 1.6], goal: [11.0, 1.6]}
  - {name: r02, start: [11.0, 1.6], goal: [1.0, 1.6]}
  - {name: r03, start: [1.0, 3.5], goal: [11.0, 5.5]}
  - {name: r04, start: [11.0, 5.5], goal: [1.0, 3.5]}
  - {name: r05, start: [1.0, 5.5], goal: [10.8, 2.5]}
  - {name: r06, start: [10.8, 4.5], goal: [1.0, 5.5]}
  - {name: r07, start: [0.5, 0.5], goal: [11.5, 6.5]}
  - {name: r08, start: [11.5, 0.5], goal: [0.5, 6.5]}
  - {name: r09, start: [0.5, 6.5], goal: [11.5, 0.5]}
  - {name: r10, start: [11.5, 6.5], goal: [0.5, 0.5]}
