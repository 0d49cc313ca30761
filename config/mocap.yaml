# The controller on a real pose source: motion capture for pose, the flight controller's gyro
# for imu, no simulator. Wall-clock time (no use_sim_time), realtime mode.
#
#   ros2 launch vtol_tracking controller.launch.py config:=mocap.yaml \
#        pose_topic:=/vrpn_mocap/uav1/pose imu_topic:=/mavros/imu/data namespace:=uav1
# or by hand:
#   ros2 run vtol_tracking trajectory_generator --ros-args --params-file mocap.yaml -r __ns:=/uav1
#   ros2 run vtol_tracking controller --ros-args --params-file mocap.yaml -r __ns:=/uav1 \
#        -r pose:=/vrpn_mocap/uav1/pose -r imu:=/mavros/imu/data
# cmd/wrench (body FLU: force.z = thrust N, torque N m) goes to your mixer / thrust-torque
# interface. A mocap PoseStamped must be REP-103 (ENU world, FLU body); convert NED/FRD sources
# with vtol_tracking.core.frames (quat_ned_frd_to_enu_flu) before they reach `pose`.
#
# The control period is the mocap rate. Table 1's gains need >= 470 Hz (their attitude loop
# runs at ~750 1/s); these are retuned for a 1.5 kg quadrotor at 250 Hz and pass the
# certificate there (vtol-tracking check-gains config/mocap.yaml): Assumption 1 case (c),
# (36) margin ~700, sampling h * lambda_max = 0.72 <= 1.6.
# plant.* / initial.* are only used by `vtol-tracking simulate --config config/mocap.yaml`
# (an offline rehearsal of this file).
/**:
  ros__parameters:
    scenario: mocap
    world_frame: world                # the mocap frame (ENU)
    body_frame: base_link             # FLU
    mode: realtime                    # compute on each pose as it arrives, latest imu/reference
    executor: events
    raw_io: true
    require_certificate: true
    reference_durability: transient_local
    diagnostics_decimation: 25        # controller/* at 10 (250 Hz) or 8 Hz: off the hot path

    vehicle:
      mass: 1.5                       # kg: weigh it
      inertia: [0.015, 0.015, 0.025]  # kg m^2, diagonal, body FLU
      gravity: 9.81                   # m/s^2

    gains:
      k_p: 0.3
      k_d: 0.5
      lambda: 1.0
      k_theta1: 1.5
      k_theta2: 1.5
      k_beta: 20.0
      k_q: 104.0
      k_omega: 3.0
      l_p: 1.5
      l_v: 0.8
    limits:                           # what the vehicle's actuators give; the controller clips to it
      min_thrust: 0.5                 # N, rotors at idle
      max_thrust: 30.0                # N, 2x weight; >= Lambda of (24) = 22.7 N: never binds
      max_torque: [1.0, 1.0, 0.5]     # N m per body axis: measure them (README)

    trajectory:
      type: figure_eight
      center: [0.0, 0.0, 1.2]         # m, in the mocap world frame
      amplitude: [1.0, 1.0]           # m
      omega: 0.3                      # rad/s
      start_time: 0.0
    autostart: false                  # hold p_d(0) until: ros2 service call /uav1/trajectory_generator/start std_srvs/srv/Trigger
    lookahead: 0.02                   # s: >= one reference period

    control_rate: 250.0               # Hz: the mocap rate (used by the certificate's sampling check)
    reference_rate: 100.0             # Hz: the controller evaluates it in between (Taylor)

    # offline rehearsal only (no simulator runs with this file)
    plant:
      mass: 1.5
      inertia: [0.015, 0.015, 0.025]
      gravity: 9.81
      max_thrust: 30.0                # N
      max_torque: [1.0, 1.0, 0.5]     # N m
    initial:
      position: [0.0, 0.0, 1.2]
      velocity: [0.0, 0.0, 0.0]
      orientation: [0.0, 0.0, 0.0, 1.0]
      angular_velocity: [0.0, 0.0, 0.0]
    plant_rate: 1000.0
    imu_rate: 250.0
    duration: 30.0
