# config/mocap.yaml for a 200 Hz motion-capture system (issue 7 section 6): the same vehicle and
# layout, with gains that pass the certificate at 200 Hz for either angular-velocity source
# (Table 1's do not; config/mocap.yaml's are tuned for 250 Hz with a gyro). Run it as mocap.yaml:
#
#   ros2 launch vtol_tracking controller.launch.py config:=mocap_200hz.yaml \
#        pose_topic:=/vrpn_mocap/uav1/pose imu_topic:=/mavros/imu/data namespace:=uav1
#   vtol-tracking check-gains config/mocap_200hz.yaml                                  # gyro
#   vtol-tracking check-gains config/mocap_200hz.yaml --angular-velocity-source pose  # no gyro
#
# How the gains were derived (checks of vtol_tracking/core/gains.py):
# * Table 1 fails at 200 Hz through sampling alone. Its fastest attitude mode is the rate loop,
#   lambda ~ k_beta/2 + k_Omega/J_i = 20 + 30/0.04 = 770 1/s on yaw: h*lambda = 3.75 > 1.6, and
#   the paper scenario diverges within 0.1 s at 200 Hz.
# * Assumption 1 involves only k_theta1 + k_theta2, and (36) only k_q k_beta and the observer
#   gains L_p, L_v; neither involves k_Omega or the inertia. So every Table 1 gain is kept
#   (case (c): k_theta1 + k_theta2 = 3 <= g; (36): k_q k_beta = 1600 > 1345 for the figure eight
#   below, > 1330 for the paper's helix) and k_Omega alone is lowered.
# * Linearized attitude loop per axis (gains.attitude_loop_rates): q~' = omega~/2,
#   J_i omega~' = -K_q q~ - K_w omega~, K_q = k_q + k_Omega k_beta, K_w = J_i k_beta/2 + k_Omega.
#   k_Omega = 0.5: K_q = 60 (Table 1: 1240), and
#     this vehicle, J = (0.015, 0.015, 0.025): omega_n = 45, 45, 35 rad/s, damping 0.60, 0.60, 0.58;
#     Table 1's, J = (0.13, 0.13, 0.04):       omega_n = 15, 15, 27 rad/s, damping 0.79, 0.79, 0.59.
# * Sampling with the gyro: h*lambda_max = 0.13 (Table 1's airframe: 0.08) <= 1.6.
# * Sampling with omega from pose (least-squares window 4, delay 7.5 ms at 200 Hz): the exact
#   discrete-time attitude loop with the estimator in the feedback keeps a gain margin of 2.64
#   (Table 1's airframe: 4.94) >= 1.25; with 5 ms of pose latency 1.30 (2.62). The pose source
#   is what limits k_Omega: k_Omega = 1 fails here with 5 ms latency (Table 1's airframe passes up
#   to k_Omega = 1.5), and a longer window (less rate noise, more delay) needs a smaller k_Omega.
# * Offline, the paper scenario (config/paper.yaml with these gains, at 200 Hz) converges with
#   either source: |e| = 0.44, 0.033, 1e-4 m at 10, 20, 40 s, settled (< 5 cm) after 16.6 s
#   (Table 1 at 500 Hz: 0.28, 0.030, 1e-4 m, 16.3 s). test/core/test_gains.py checks the
#   certificate and the convergence; bench/bench_pose_rate.py compares imu and pose with noise.
# plant.* / initial.* are only used by `vtol-tracking simulate --config config/mocap_200hz.yaml`.
/**:
  ros__parameters:
    scenario: mocap_200hz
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
      k_beta: 40.0
      k_q: 40.0
      k_omega: 0.5                    # Table 1: 30 (see the derivation above)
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

    control_rate: 200.0               # Hz: the mocap rate (used by the certificate's sampling check)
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
    imu_rate: 200.0
    duration: 30.0
