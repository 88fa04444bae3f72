# Parameters of the manipulator graph (a ROS 2 parameters file). Every parameter a node
# declares is listed in its PARAMETERS table; `robolab launch manipulator --set NODE.PARAM=V`
# overrides one. `/**` sets a parameter on every node that declares it (ROS 2 file syntax):
# plant and controllers share one command_interface (`--set /**.command_interface=effort`).
/**:
  ros__parameters:
    command_interface: position
    # joint | endpoint_position | endpoint_force: which controller commands the plant
    # (the endpoint controller always publishes /endpoint_controller/pose)
    mode: joint

manipulator_plant:
  ros__parameters:
    robot_description: iiwa
    joints: [lbr_iiwa_joint_1, lbr_iiwa_joint_2, lbr_iiwa_joint_3, lbr_iiwa_joint_4,
             lbr_iiwa_joint_5, lbr_iiwa_joint_6, lbr_iiwa_joint_7]
    initial_positions: [0.0, 0.6, 0.0, -1.3, 0.0, 0.8, 0.0]
    time_step: 0.001
    publish_rate: 500.0
    real_time_factor: 1.0
    command_timeout: 0.5
    max_position_step: 0.5   # rad: a position command farther than this from the arm is refused
    clock_rate: 100.0        # Hz of sim time; nodes take their time from message stamps
    # SCHED_FIFO (ros2_control's thread_priority): the plant and the controllers preempt
    # other work when a message wakes them; 0 = normal scheduling (README "Real time")
    thread_priority: 50

# goals -> checked paths (README "Manipulator planner and trajectory generator")
manipulator_planner:
  ros__parameters:
    robot_description: iiwa
    base_frame: lbr_iiwa_link_0
    path_step: 0.01          # m between IK checks along a line
    max_jump: 0.2            # rad between IK checks: more means the line leaves the workspace
    pose_interpolation: cartesian   # cartesian (straight line, IK at every sample) | joint (IK at the goal, synchronised joint profile)

# paths -> timed trajectories for both controllers
trajectory_generator:
  ros__parameters:
    robot_description: iiwa
    base_frame: lbr_iiwa_link_0
    profile: scurve          # scurve | quintic | cubic | trapezoidal
    max_velocity: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]          # rad/s
    max_acceleration: [2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]      # rad/s^2
    max_jerk: [10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0]       # rad/s^3
    linear_velocity: 0.2     # m/s along a line
    linear_acceleration: 0.5
    linear_jerk: 5.0
    angular_velocity: 0.5    # rad/s
    angular_acceleration: 1.0
    angular_jerk: 10.0
    point_period: 0.01       # s between published trajectory points
    replan_lead_time: 0.2    # s: a new plan starts this long after the latest joint state

# executes /joint_trajectory_controller/joint_trajectory like joint_trajectory_controller
joint_controller:
  ros__parameters:
    thread_priority: 50
    robot_description: iiwa
    joints: [lbr_iiwa_joint_1, lbr_iiwa_joint_2, lbr_iiwa_joint_3, lbr_iiwa_joint_4,
             lbr_iiwa_joint_5, lbr_iiwa_joint_6, lbr_iiwa_joint_7]
    # position interface: PID on the reference (reference model: omega_n, zeta = 1)
    kp: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
    ki: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    kd: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    velocity_kp: [10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0]
    velocity_ki: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    reference_omega_n: [10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0]
    # PID (2.28) of the position/velocity interfaces: derivative filter Kd/(tau_f s + 1), s
    # (0 = none); the command is limited to the URDF's position/velocity limits, with
    # anti-windup clamp | back_calculation | none
    tau_f: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    anti_windup: clamp
    # joint states further apart than this (s) mean the inputs stopped (a cut link, a stalled
    # driver) and the plant held: the trajectory resumes where it was, without a jump
    max_input_gap: 0.25
    # effort interface: computed_torque | inertia_pd | pd_gravity (3.6)
    effort_law: computed_torque
    effort_kp: [100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0]   # 1/s^2 (omega_n^2)
    effort_kd: [20.0, 20.0, 20.0, 20.0, 20.0, 20.0, 20.0]          # 1/s (2 zeta omega_n)
    pd_kp: [172.0, 247.0, 52.3, 53.7, 1.26, 0.876, 0.1]           # N m/rad
    pd_kd: [34.3, 49.4, 10.5, 10.7, 0.253, 0.175, 0.02]           # N m s/rad
    # joint_trajectory_controller constraints
    path_tolerance: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]      # rad, 0 = not enforced (e.g. 0.3 on a real arm)
    goal_tolerance: [0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01]
    stopped_velocity_tolerance: 0.01
    goal_time: 0.0
    accept_goal_joints: false   # /goal_joints goes to the planner
    max_velocity: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    # the joint step response must meet this (test/test_graph_trajectory.py)
    step_overshoot_max: 5.0     # %
    step_settling_time_max: 1.0 # s, 2 % band

# endpoint position / force control, laws §3.4-§3.7 (README "Endpoint controller");
# commands the plant only in the endpoint modes (mode: above)
endpoint_controller:
  ros__parameters:
    thread_priority: 50
    max_input_gap: 0.25                # s, as the joint controller's
    robot_description: iiwa
    base_frame: lbr_iiwa_link_0
    tip_frame: lbr_iiwa_link_7
    tool_offset: [0.0, 0.0, 0.0]       # m in tip_frame; the plant's tool_offset must match
    kp: [10.0, 10.0, 10.0, 10.0, 10.0, 10.0]                 # 1/s, (3.8)
    stiffness: [1000.0, 1000.0, 1000.0, 5.0, 5.0, 5.0]       # N/m, N m/rad, (3.10)
    damping: [60.0, 60.0, 60.0, 0.1, 0.1, 0.1]               # N s/m, N m s/rad
    force_gain: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]               # (3.13), dimensionless
    force_admittance: [0.002, 0.002, 0.002, 0.02, 0.02, 0.02]  # (3.16), m/(N s)
    force_damping: [60.0, 60.0, 60.0, 0.1, 0.1, 0.1]
    force_axes: [false, false, true, false, false, false]   # base-frame axes x y z rx ry rz
    # F_m of the force laws: sensor (wrist F/T) | joint_torques (F = J^-T (tau - C qd - G),
    # (4.9), from the /joint_states effort; velocity interface only)
    wrench_source: sensor
    dynamics: full                     # none | gravity | full (torque laws)
    null_space_task: posture           # none | posture | joint_limits | manipulability
    posture: [0.0, 0.6, 0.0, -1.3, 0.0, 0.8, 0.0]
    max_joint_velocity: [1.5, 1.5, 1.5, 1.5, 1.5, 1.5, 1.5]  # rad/s

# The launcher's own settings (robolab_launcher is the launcher's ROS node; no graph node has
# that name, so this stays a valid ROS 2 parameters file). Respawn, as ros2 launch's
# Node(respawn=True, respawn_delay=S): a node that exits unexpectedly is started again after
# respawn_delay s of wall time; `--respawn NODE,...` / `--respawn-delay S` do the same from the
# command line. A node whose runs keep ending within 60 s is restarted at most respawn_max
# times in a row (the delay doubling each time); a plant is never respawned (README "Kill and
# come back").
robolab_launcher:
  ros__parameters:
    respawn_max: 5
    joint_controller: {respawn: false, respawn_delay: 1.0}
    endpoint_controller: {respawn: false, respawn_delay: 1.0}
    trajectory_generator: {respawn: false, respawn_delay: 1.0}
    manipulator_planner: {respawn: false, respawn_delay: 1.0}
