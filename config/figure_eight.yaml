# A planar figure eight (lemniscate of Gerono) at 1.5 m, with the paper's Table 1 gains.
#
# FRAMES: REP-103 (world ENU-like z up, body FLU), like every config here.
# Reference: x = c_x + a_x sin(w t), y = c_y + a_y sin(w t) cos(w t), z = c_z; period 2 pi / w = 21 s.
# The gain certificate holds at 500 Hz (vtol-tracking check-gains config/figure_eight.yaml):
#   Assumption 1 case (c) (p_ddot_d3 = 0, k_theta1 + k_theta2 = 3 <= g), (36) with margin ~216,
#   sampling h * lambda_max = 1.50 <= 1.6. Below ~470 Hz the sampled loop is not certified.
/**:
  ros__parameters:
    scenario: figure_eight
    world_frame: world
    body_frame: base_link
    mode: lockstep                    # lockstep | realtime (controller and simulator)

    vehicle:                          # the controller's model
      mass: 3.0                       # kg
      inertia: [0.13, 0.13, 0.04]     # kg m^2, diagonal, body FLU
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
      type: figure_eight
      center: [0.0, 0.0, 1.5]         # m, world: the crossing point
      amplitude: [2.0, 2.0]           # m (a_x, a_y)
      omega: 0.3                      # rad/s

    plant:                            # the simulated truth (same as the model here)
      mass: 3.0
      inertia: [0.13, 0.13, 0.04]
      gravity: 9.8
      max_thrust: 0.0                 # N; 0 = no limit
      max_torque: [0.0, 0.0, 0.0]     # N m per axis; 0 = no limit

    initial:                          # at rest on the ground, off the start point
      position: [-1.0, 1.0, 0.0]      # m, world
      velocity: [0.0, 0.0, 0.0]       # m/s, world
      orientation: [0.0, 0.0, 0.0, 1.0]  # (x, y, z, w), body FLU -> world
      angular_velocity: [0.0, 0.0, 0.0]  # rad/s, body FLU

    control_rate: 500.0               # Hz
    plant_rate: 1000.0                # Hz (RK4)
    reference_rate: 100.0             # Hz: between samples the controller evaluates the
                                      # reference by its Taylor polynomial to snap (1e-9 m off)
    lookahead: 0.02                   # s: >= one reference period + clock_decimation periods
    clock_decimation: 5               # /clock every 5th step (the nodes only need it for timers)
    imu_rate: 500.0                   # Hz
    duration: 40.0                    # s (vtol-tracking sim / simulate)
