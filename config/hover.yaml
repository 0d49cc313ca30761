# Hover: go to a fixed point and stay there, from a tilted, moving, yawing start.
#
# FRAMES: REP-103 (world ENU-like z up, body FLU). Table 1 gains; the certificate holds at
# 500 Hz (Assumption 1 case (c): p_ddot_d = 0; (36) margin ~284; sampling 1.50 <= 1.6).
/**:
  ros__parameters:
    scenario: hover
    world_frame: world
    body_frame: base_link
    mode: lockstep

    vehicle:
      mass: 3.0                       # kg
      inertia: [0.13, 0.13, 0.04]     # kg m^2, body FLU
      gravity: 9.8                    # m/s^2

    gains:                            # Table 1
      k_p: 0.3
      k_d: 0.5
      lambda: 1.0
      k_theta1: 1.5
      k_theta2: 1.5
      k_beta: 40.0
      k_q: 40.0
      k_omega: 30.0
      l_p: 1.5
      l_v: 0.8
    limits:                           # what the vehicle's actuators give; the controller clips to it
      min_thrust: 1.0                 # N, rotors at idle
      max_thrust: 60.0                # N, 2x weight; >= Lambda of (24) = 45.3 N: never binds
      max_torque: [5.0, 5.0, 1.0]     # N m per body axis (a 3 kg quadrotor, 0.25 m arms)

    trajectory:
      type: hover
      position: [0.0, 0.0, 2.0]       # m, world

    plant:
      mass: 3.0
      inertia: [0.13, 0.13, 0.04]
      gravity: 9.8
      max_thrust: 0.0
      max_torque: [0.0, 0.0, 0.0]

    initial:
      position: [1.0, -1.0, 0.5]      # m, world
      velocity: [0.5, 0.0, 0.0]       # m/s, world
      orientation: [0.1305261922, 0.0, 0.0, 0.9914448614]  # 15 deg roll (x, y, z, w)
      angular_velocity: [0.0, 0.0, 0.2]  # rad/s, body FLU: slowly yawing

    control_rate: 500.0
    plant_rate: 1000.0
    reference_rate: 100.0             # Hz: between samples the controller evaluates the
                                      # reference by its Taylor polynomial to snap (1e-9 m off)
    lookahead: 0.02                   # s: >= one reference period + clock_decimation periods
    clock_decimation: 5               # /clock every 5th step (the nodes only need it for timers)
    imu_rate: 500.0
    duration: 30.0
