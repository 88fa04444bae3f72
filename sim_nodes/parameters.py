"""Parameter tables of the plants, apart from the plant code so that the launcher can check
``--set`` names and values without loading the physics engine (importing pybullet prints a
banner and takes time)."""

from robolab_ros.ros.params import Param, finite_list, non_negative, one_of, positive, priority
from robolab_ros.robots import IIWA_JOINTS, IIWA_READY


def _names(v):
    ok = all(isinstance(x, str) for x in v)
    return None if ok else 'a list of node names'


def _fraction(v):
    return None if isinstance(v, float) and 0.0 <= v < 1.0 else 'a number in [0, 1)'

MANIPULATOR_PLANT = {
    'robot_description': Param('iiwa', "URDF to load: 'iiwa', 'planar_2dof' or a file path"),
    'joints': Param(list(IIWA_JOINTS), 'joint names; order of /joint_states and commands'),
    'initial_positions': Param(list(IIWA_READY),
                               'start configuration, rad (a bent ready pose)', finite_list()),
    'time_step': Param(0.001, 'physics step, s of sim time', positive),
    'publish_rate': Param(500.0, '/joint_states rate, Hz of sim time', positive),
    'clock_rate': Param(100.0, '/clock rate, Hz of sim time (every /clock wakes every sim-time '
                        'node: 1 kHz costs each ~14 % of a core, 100 Hz ~1 %)', positive),
    'real_time_factor': Param(1.0, 'sim seconds per wall second; 0 = as fast as possible',
                              non_negative),
    'command_interface': Param('position', 'which command topic the plant obeys',
                               one_of('position', 'velocity', 'effort')),
    'command_timeout': Param(0.5, 's of sim time without a valid command before holding',
                             positive, live=True),
    # 0.5 rad: 2.5x the 0.2 rad steps of the tests and `tune zn`, >10x the finite servo's
    # lag and sag at 1 rad/s; a 1 rad jump or an all-zeros command from the ready pose
    # (1.3 rad on joint 4) is refused (README "Safety envelope")
    'max_position_step': Param(0.5, 'position interface: a command farther than this from the '
                               'measured position is refused and the last valid command '
                               'stays, rad', positive),
    'ready_subscribers': Param([''], 'start of the graph: sim time stays at 0 and no physics '
                               'steps until each of these nodes subscribes to /joint_states '
                               "(a name ending in '*' is a prefix); [''] = start at once",
                               _names),
    'ready_timeout': Param(20.0, 'wall s to wait for ready_subscribers; then one line names '
                           'the missing ones and the plant starts anyway', positive),
    'thread_priority': Param(0, 'SCHED_FIFO priority of the process, 1..99 (ros2_control '
                             "convention); 0 = normal scheduling", priority),
    'lockstep': Param(False, 'after each /joint_states wait (up to lockstep_timeout of wall '
                      'time) for the command that answers it, so a starved controller never '
                      'falls behind the physics (a test mode, like Gazebo lockstep); off = '
                      'the plant runs on its own clock like a real robot'),
    'lockstep_timeout': Param(1.0, 'lockstep: wall seconds to wait for an answer; after a '
                              'miss the plant runs free until the next command', positive),
    'drop_joint_states': Param(0.0, 'test mode: fraction of /joint_states left unpublished, '
                               'at random (lost ticks); 0 = none', _fraction),
    'drop_seed': Param(0, 'seed of the random choice of dropped /joint_states'),
    'motor_loop': Param('ideal', "the joint motors (§3.3): 'ideal' = PyBullet's constraint "
                        "motors for position/velocity and exact torques for effort; 'finite' "
                        '= the motor loops with the gains and saturation below: a servo '
                        '(3.3) that gives way under load, a current loop (3.4) that lags',
                        one_of('ideal', 'finite')),
    'servo_bandwidth': Param(60.0, "motor_loop finite: servo bandwidth omega_s, rad/s "
                             '(stiffness M_jj omega_s^2 per joint)', positive),
    'servo_damping_ratio': Param(0.7, 'motor_loop finite: servo damping ratio zeta '
                                 '(damping 2 zeta M_jj omega_s)', positive),
    'current_loop_bandwidth': Param(2000.0, 'motor_loop finite, effort interface: '
                                    'bandwidth of the current (torque) loop, rad/s',
                                    positive),
    'motor_torque_fraction': Param(1.0, 'motor_loop finite: motor torque limit as a fraction '
                                   "of the URDF's effort limit", positive),
    'position_gain': Param(0.3, "PyBullet motor positionGain (position/velocity/hold modes)",
                           positive),
    'velocity_gain': Param(1.0, 'PyBullet motor velocityGain', positive),
    'hold_kp': Param(100.0, 'effort-mode hold stiffness, 1/s^2 (times the mass matrix)',
                     positive),
    'hold_kd': Param(20.0, 'effort-mode hold damping, 1/s (times the mass matrix)',
                     non_negative),
    # endpoint, wrist force/torque sensor, pushes
    'tip_frame': Param('lbr_iiwa_link_7', 'endpoint link: /external_wrench acts at its origin '
                       'plus tool_offset'),
    'tool_offset': Param([0.0, 0.0, 0.0], 'endpoint in the tip link frame, m',
                         finite_list(3)),
    'tool_tip_radius': Param(0.0, 'radius of a massless spherical tool tip centred at the '
                             'endpoint (collision only, a single contact point), m; 0 = none',
                             non_negative),
    'ft_sensor_frame': Param('lbr_iiwa_link_7', 'link of the wrist force/torque sensor; the '
                             'sensor frame is its URDF frame and it measures every contact '
                             'on this link and the links after it'),
    'external_wrench_timeout': Param(0.1, 's of sim time a /external_wrench push lasts '
                                     'after its last message', positive),
    'max_external_force': Param(500.0, 'N: a /external_wrench push with a larger force '
                                '(or a torque larger than a tenth of it in N m) is dropped',
                                positive),
    # contact surface (a wall or table): a fixed box
    'contact_surface': Param(False, 'add the contact surface box to the world'),
    'surface_position': Param([0.75, 0.0, 0.2], 'box centre in the world (= base) frame, m',
                              finite_list(3)),
    'surface_rpy': Param([0.0, 0.0, 0.0], 'box orientation, roll-pitch-yaw (extrinsic x-y-z), '
                         'rad', finite_list(3)),
    'surface_half_extents': Param([0.25, 0.4, 0.05], 'box half extents, m', finite_list(3)),
    'surface_stiffness': Param(10000.0, 'contact stiffness, N/m', positive),
    'surface_damping': Param(100.0, 'contact damping, N s/m', non_negative),
    'surface_friction': Param(0.5, 'Coulomb friction coefficient', non_negative),
}


VEHICLE_PLANT = {
    'robot_description': Param('racecar', "URDF: 'racecar' (pybullet_data racecar/racecar.urdf) "
                               'or a file path with the same joint names'),
    'steering_joints': Param(['left_steering_hinge_joint', 'right_steering_hinge_joint'],
                             'left and right steering hinges (position control, Ackermann)'),
    'drive_joints': Param(['left_rear_wheel_joint', 'right_rear_wheel_joint'],
                          'driven rear wheels (velocity control)'),
    'free_joints': Param(['left_front_wheel_joint', 'right_front_wheel_joint'],
                         'undriven wheels (motors off: they roll freely)'),
    'wheel_radius': Param(0.05, 'driven wheel radius, m', positive),
    'max_steer': Param(0.6, 'bicycle steering limit, rad (larger commands are clipped, logged)',
                       positive),
    'max_speed': Param(5.0, 'speed limit, m/s (larger commands are clipped, logged)', positive),
    'drive_force': Param(10.0, 'rear wheel motor torque limit, N m', positive),
    'brake_force': Param(10.0, 'rear wheel torque limit while braking, N m', positive),
    'steer_force': Param(10.0, 'steering hinge torque limit, N m', positive),
    'initial_pose': Param([0.0, 0.0, 0.0], 'start pose of base_link (x m, y m, yaw rad) in odom',
                          finite_list(3)),
    'time_step': Param(0.002, 'physics step, s of sim time', positive),
    'clock_rate': Param(100.0, '/clock rate, Hz of sim time (each /clock costs every sim-time '
                        'node CPU; a 50 Hz controller needs 100)', positive),
    'odom_rate': Param(100.0, '/odom and /vehicle/joint_states rate, Hz of sim time', positive),
    'sensor_rate': Param(20.0, '/lead_vehicle and /lane_visible rate, Hz of sim time',
                         positive),
    'real_time_factor': Param(1.0, 'sim seconds per wall second; 0 = as fast as possible',
                              non_negative),
    'reference_timeout': Param(1.0, 's of sim time without a valid reference before braking',
                               positive),
    'lead_vehicle': Param(True, 'simulate a preceding vehicle driving /plan ahead'),
    'lead_headway': Param(1.0, 'distance of the lead vehicle ahead along /plan, m', positive),
    'lane_blocked_from': Param(0.0, 'arc length along /plan (m) of the ego vehicle at which the '
                               'lead vehicle starts blocking the camera (/lane_visible false)',
                               non_negative),
    'lane_blocked_until': Param(0.0, 'arc length (m) at which it stops blocking (<= from: never)',
                                non_negative),
}

DIFF_DRIVE_PLANT = {
    'robot_description': Param('husky', "URDF: 'husky' (pybullet_data husky/husky.urdf) or a "
                               'file path with the same joint names'),
    'left_joints': Param(['front_left_wheel', 'rear_left_wheel'], 'left wheels (wheel A)'),
    'right_joints': Param(['front_right_wheel', 'rear_right_wheel'], 'right wheels (wheel B)'),
    'wheel_radius': Param(0.17775, 'wheel radius r of (9.19), m', positive),
    'wheel_separation': Param(0.5708, 'distance between left and right wheels, 2 l of (9.19), m',
                              positive),
    'max_wheel_torque': Param(100.0, 'wheel motor torque limit, N m', positive),
    'max_speed': Param(1.0, "linear.x limit, m/s (the husky's top speed; larger commands are "
                       'clipped, logged)', positive),
    'max_yaw_rate': Param(2.0, 'angular.z limit, rad/s (larger commands are clipped, logged)',
                          positive),
    'lateral_friction_ratio': Param(0.1, 'sideways / rolling friction of the wheel contacts '
                                    '(anisotropic; a skid-steer turns by sliding its wheels)',
                                    positive),
    'initial_pose': Param([0.0, 0.0, 0.0], 'start pose (x m, y m, yaw rad) in odom',
                          finite_list(3)),
    'time_step': Param(0.002, 'physics step, s of sim time', positive),
    'clock_rate': Param(100.0, '/clock rate, Hz of sim time', positive),
    'odom_rate': Param(100.0, '/odom, /ground_truth/odom, /vehicle/joint_states rate, Hz of '
                       'sim time', positive),
    'real_time_factor': Param(1.0, 'sim seconds per wall second; 0 = as fast as possible',
                              non_negative),
    'command_timeout': Param(0.5, 's of sim time without a valid cmd_vel before stopping',
                             positive),
}
