# The same 1.5 kg quadrotor through MAVROS (ROS 2, 2.x) to PX4 1.16 (or ArduPilot Copter with
# GUID_OPTIONS bit 3, thrust as thrust): the controller's Q_d, omega_d and T go to
# mavros/setpoint_raw/attitude (AttitudeTarget); pose and imu come from MAVROS.
#
#   ros2 launch mavros px4.launch fcu_url:=/dev/ttyUSB0:921600
#   ros2 param set /mavros/setpoint_raw thrust_scaling 1.0       # else MAVROS drops the thrust
#   ros2 launch vtol_tracking mavros.launch.py config:=mavros.yaml
#   ros2 service call /mavros/set_mode mavros_msgs/srv/SetMode "{custom_mode: OFFBOARD}"
#   ros2 service call /mavros/cmd/arming mavros_msgs/srv/CommandBool "{value: true}"
#   ros2 service call /trajectory_generator/start std_srvs/srv/Trigger
#
# Theorem 1 covers the position loop only, with the autopilot's attitude controller inside it.
# The paper's attitude gains below fly nothing here; the controller still checks the
# certificate with them. docs/flying.md: what to measure and how, the checklist, failsafes.
#
# The control period is the rate of mavros/local_position/pose: PX4 streams LOCAL_POSITION_NED
# at 30 Hz on an onboard link by default; raise it to 100 Hz (MAVROS:
# `ros2 service call /mavros/set_message_interval mavros_msgs/srv/MessageInterval
# "{message_id: 32, message_rate: 100.0}"`, and 31 ATTITUDE_QUATERNION) or lower control_rate
# and re-run `vtol-tracking check-gains config/mavros.yaml`.
/**:
  ros__parameters:
    scenario: mavros
    world_frame: map                  # MAVROS local_position frame_id (ENU)
    body_frame: base_link             # FLU
    mode: realtime
    executor: events
    raw_io: true
    require_certificate: true

    vehicle:                          # the controller's model: measure it (docs/flying.md)
      mass: 1.5                       # kg, with battery, on a scale
      inertia: [0.015, 0.015, 0.025]  # kg m^2, body FLU: bifilar pendulum per axis
      gravity: 9.81                   # m/s^2

    gains:                            # certified at 100 Hz (check-gains)
      k_p: 0.3
      k_d: 0.5
      lambda: 1.0
      k_theta1: 1.5
      k_theta2: 1.5
      k_beta: 20.0
      k_q: 104.0
      k_omega: 2.0
      l_p: 1.5
      l_v: 0.8
    limits:                           # what the controller clips to: inside the actuator model
      min_thrust: 0.5                 # N: keeps the rotors turning
      max_thrust: 28.0                # N, below actuators.max_thrust: no clipping in the bridge
      max_torque: [1.0, 1.0, 0.3]     # N m, below actuators.max_torque

    trajectory:
      type: figure_eight
      center: [0.0, 0.0, 1.2]         # m, MAVROS local frame (ENU): its origin is EKF2's
      amplitude: [1.0, 1.0]           # m
      omega: 0.3                      # rad/s
      start_time: 0.0
    autostart: false                  # generator: hold p_d(0) until ~/start (bridges: activate)
    lookahead: 0.01                   # s

    control_rate: 100.0               # Hz: the local_position/pose rate (certificate sampling check)
    reference_rate: 100.0             # Hz

    # the actuator model: what normalized 1 means (PX4 1.16 control allocator, docs/flying.md)
    actuators:
      max_thrust: 30.0                # N at normalized thrust 1: 4 x 7.5 N (thrust stand, or
                                      # m g / hover_thrust_estimate)
      max_torque: [2.4, 2.4, 0.48]    # N m: not used in attitude mode (PX4 allocates the torque)
      thr_mdl_fac: 0.3                # = PX4's THR_MDL_FAC (PX4 applies it; the bridge reports it)

    # mavros_bridge
    publish_attitude_target: true     # the controller publishes cmd/attitude_target
    body_rates: true                  # AttitudeTarget.body_rate = omega_d (type_mask 0)
    final_setpoint: hover             # on deactivate / Ctrl-C: level at the heading, hover thrust
    mavros:
      attitude_target: /mavros/setpoint_raw/attitude
      state: /mavros/state

    # only the simulator reads these (a rehearsal with the simulated PX4; docs/flying.md)
    autopilot:
      type: mavros
      offboard_loss_timeout: 1.0      # s: PX4's default COM_OF_LOSS_T
      offboard_loss_action: land      # COM_OBL_RC_ACT 4
      motor_time_constant: 0.03       # s
    plant:
      mass: 1.5
      inertia: [0.015, 0.015, 0.025]
      gravity: 9.81
    initial:
      position: [0.0, 0.0, 1.2]
      velocity: [0.0, 0.0, 0.0]
      orientation: [0.0, 0.0, 0.0, 1.0]
      angular_velocity: [0.0, 0.0, 0.0]
    plant_rate: 1000.0
    imu_rate: 100.0
    duration: 30.0
