# All 300 BARN worlds (Daffan/the-barn-challenge), 10 runs each,
# judged as run.py judges them (success within 1 m of the goal, a collision or 100 s
# on BARN's clock end a run; score = 1[success] OT / clip(T, 2 OT, 8 OT), OT = L / 2). See
# docs/guide.md, "BARN", for the layout, the robot, the noise and what differs from Gazebo.
# Each world is one scenario (barn_N, on map barn_N); trial i of a world is its run i, and every row of
# trials.csv has the barn_* columns.
name: barn_all
description: "BARN, all 300 worlds, 10 runs each, BARN's success, time and score"
base_seed: 2026
profile: article
# nav2's controllers (issue 24) beside the DWA and SOA-DWA: each row depends only on the world and
# seed of its trial, not on which other algorithms run (experiments/runner.py)
algorithms: [dwa, soa_dwa, soa_dwa_plus, dwb, mppi, rpp]
reference_algorithm: soa_dwa
# The Jackal: the circumscribed disc of its footprint (costmap_common_params.yaml: 0.42 x 0.33 m,
# hypot(0.21, 0.165) = 0.2671 m, rounded up), which every BARN A* path clears (up to 0.375 m);
# the limits of the BARN DWA baseline (base_local_planner_params.yaml): max_vel_x 0.5,
# max_vel_theta 1.57, acc_lim_x 10, acc_lim_theta 20 (min_vel_x 0.1 and in-place turns: soadwa's
# window starts at 0, which holds both).
robot:
  radius_m: 0.268
  min_speed: 0.0
  max_speed: 0.5
  max_yaw_rate: 1.57
  max_accel: 10.0
  max_yaw_accel: 20.0
simulation:
  goal_tolerance_m: 1.0  # run.py: success within 1 m of the goal
  max_time_s: 110.0      # BARN's 100 s run on a clock that starts once the robot has moved 0.1 m
keep_trajectories: 1
scenarios:
  - name: barn
    kind: static_known   # the Jackal's 30 m laser sees the field from the start; soadwa plans once
    barn: {worlds: all, runs: 10, start_noise_m: 0.05, sensor_noise_m: 0.01}
    perturbation: {heading_deg: 2.0}
