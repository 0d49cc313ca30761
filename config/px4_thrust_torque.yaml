# A 1.5 kg quadrotor (450 mm X frame, 10" props) flown through PX4 1.16 in thrust/torque
# Offboard: controller + px4_bridge + trajectory_generator, wall-clock time.
#
#   MicroXRCEAgent serial --dev /dev/ttyUSB0 -b 921600        # or: udp4 -p 8888
#   ros2 launch vtol_tracking px4.launch.py config:=px4_thrust_torque.yaml
#   ros2 service call /px4_bridge/offboard std_srvs/srv/Trigger    # stream first, then
#   ros2 service call /px4_bridge/arm std_srvs/srv/Trigger         # (the bridge never arms)
#   ros2 service call /trajectory_generator/start std_srvs/srv/Trigger
#
# Theorem 1 covers this whole loop, up to the actuator model below: the paper's torque law
# closes the attitude loop through PX4's mixer. docs/flying.md: what to measure and how, the
# pre-flight checklist, what PX4 does when the stream stops.
#
# The control period is the odometry rate: 100 Hz with PX4's default dds_topics.yaml
# (vehicle_odometry rate_limit 100; vehicle_angular_velocity not published, so imu comes from
# the odometry's angular_velocity). k_omega = 2 keeps the sampled attitude loop certified at
# 100 Hz: `vtol-tracking check-gains config/px4_thrust_torque.yaml` (h lambda_max = 0.90).
/**:
  ros__parameters:
    scenario: px4_thrust_torque
    world_frame: world                # PX4's local frame as REP-103 (x east, y north, z up)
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
      center: [0.0, 0.0, 1.2]         # m, PX4's local frame (ENU here): its origin is EKF2's
      amplitude: [1.0, 1.0]           # m
      omega: 0.3                      # rad/s
      start_time: 0.0
    autostart: false                  # generator: hold p_d(0) until ~/start (bridges: activate)
    lookahead: 0.01                   # s

    control_rate: 100.0               # Hz: the vehicle_odometry rate (certificate's sampling check)
    reference_rate: 100.0             # Hz

    # the actuator model: what normalized 1 means (PX4 1.16 control allocator, docs/flying.md)
    actuators:
      max_thrust: 30.0                # N at normalized thrust 1: 4 x 7.5 N (thrust stand, or
                                      # m g / hover_thrust_estimate)
      max_torque: [2.4, 2.4, 0.48]    # N m at normalized torque 1: fit J omega_dot = max_torque u
                                      # on a flight log (docs/flying.md); geometry gives roll and
                                      # pitch ~ 2 T_rotor d, yaw ~ 4 T_rotor k_m
      thr_mdl_fac: 0.3                # = PX4's THR_MDL_FAC (PX4 applies it; the bridge reports it)

    # px4_bridge
    output_mode: thrust_torque
    pose_source: odometry             # 'external': the controller takes a mocap pose directly
    imu_source: odometry              # 'angular_velocity' once dds_topics.yaml publishes it
    measurement_stamp: sample         # PX4's timestamp_sample (UXRCE_DDS_SYNCT = 1: agent clock)
    setpoint_timestamp: clock         # node clock in us, as PX4's ROS 2 examples
    offboard_rate: 20.0               # Hz, OffboardControlMode with the setpoints
    final_setpoint: hover             # on deactivate / Ctrl-C: hover thrust, zero torque
    px4:
      system_id: 1                    # PX4's MAV_SYS_ID

    # only the simulator reads these (a rehearsal with the simulated PX4; docs/flying.md)
    autopilot:
      type: px4
      offboard_loss_timeout: 0.5      # s: what COM_OF_LOSS_T should be for thrust/torque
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
