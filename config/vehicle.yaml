# Parameters of the vehicle graph (a ROS 2 parameters file). Every parameter a node declares
# is listed in its PARAMETERS table; `robolab launch vehicle --set NODE.PARAM=V` overrides
# one, e.g. `--set vehicle_planner.scenario=circle --set vehicle_lateral_controller.law=stanley`.
/**:
  ros__parameters:
    # vehicle geometry shared by planner (curvature check) and controller; the plant reads
    # its own from the URDF (racecar: L = 0.325 m, track 0.2 m)
    wheelbase: 0.325
    max_steer: 0.6

vehicle_plant:
  ros__parameters:
    robot_description: racecar
    initial_pose: [0.0, 0.0, 0.0]
    time_step: 0.002
    odom_rate: 100.0
    real_time_factor: 1.0
    reference_timeout: 1.0
    lead_vehicle: true
    lead_headway: 1.0
    # the lead vehicle blocks the camera between these sim times (s); equal = never
    lane_blocked_from: 0.0
    lane_blocked_until: 0.0

vehicle_planner:
  ros__parameters:
    # none | straight | circle | double_lane_change | slalom (a /route replaces it)
    scenario: double_lane_change
    start_pose: [0.0, 0.0, 0.0]
    spacing: 0.05
    dlc_scale: 0.1
    circle_radius: 2.0
    circle_angle: 6.283185307179586

vehicle_lateral_controller:
  ros__parameters:
    # stanley | path | preview | auto | lqr | mpc
    law: path
    control_rate: 50.0
    speed: 2.0
    lr: 0.155
    stanley_k: 2.5
    stanley_k_soft: 1.0
    path_k_y: 1.0
    path_x_la: 0.5
    # K_us of the racecar identified from steady-state circle runs by tools/identify_kus.py
    # (= RACECAR.K_us of robolab_ros/vehicle/bicycle.py; README, "vehicle")
    k_us: 0.06
    preview_k_ym: 0.5
    # lqr and mpc: weights on (y_e, y_e_dot, psi_e, psi_e_dot), the error model sampled at
    # control_rate over these speeds
    lqr_q: [4.0, 0.0, 1.0, 0.0]
    lqr_r: 1.0
    mpc_q: [4.0, 0.0, 1.0, 0.0]
    mpc_r: 1.0
    mpc_r_rate: 1.0
    mpc_horizon: 25
    mpc_max_steer_rate: 2.0
    model_speeds: [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
