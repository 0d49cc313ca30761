# The paper's scenario: Table 1 of Abdessameud & Tayebi (Automatica 2010), Section 5.
#
# FRAMES: every quantity below is in REP-103 frames (world ENU-like, z up; body FLU).
# The paper works z-down; its numbers are mapped here with D = diag(1, -1, -1) (pi about x):
#   x_ros = D x_paper for positions, velocities, rates; quaternion (x,y,z,w) = (q1, -q2, -q3, eta).
# So the paper's p(0) = (-2, 5, -1) is (-2, -5, 1) here, and its reference
#   p_d(t) = (10 cos(0.1 t + 2), 10 sin(0.1 t + 2.4), t)   [z down: descending at 1 m/s]
# is (10 cos(0.1 t + 2), -10 sin(0.1 t + 2.4), -t) here: the helix below with radius
# (10, -10) and climb_rate -1. The map is an exact symmetry: error norms are identical.
/**:
  ros__parameters:
    scenario: paper
    world_frame: world
    body_frame: base_link

    # The controller's vehicle model (Table 1 / Section 5).
    vehicle:
      mass: 3.0                       # kg
      inertia: [0.13, 0.13, 0.04]     # kg m^2, diagonal, body FLU
      gravity: 9.8                    # m/s^2

    # Table 1 gains.
    gains:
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
      type: helix
      center: [0.0, 0.0, 0.0]         # m, world
      radius: [10.0, -10.0]           # m, signed: x = c_x + r_x cos(w_x t + ph_x), y = c_y + r_y sin(w_y t + ph_y)
      omega: [0.1, 0.1]               # rad/s
      phase: [2.0, 2.4]               # rad
      climb_rate: -1.0                # m/s along world z (the paper descends: z down)

    # The simulated vehicle (the truth). Equal to the model here; change it to study mismatch.
    plant:
      mass: 3.0                       # kg
      inertia: [0.13, 0.13, 0.04]     # kg m^2, diagonal, body FLU
      gravity: 9.8                    # m/s^2
      max_thrust: 0.0                 # N; 0 disables saturation (the paper has none)
      max_torque: [0.0, 0.0, 0.0]     # N m per body axis; 0 disables

    # Table 1 initial conditions (controller states theta, theta_dot, psi, xi_hat, upsilon start at 0).
    initial:
      position: [-2.0, -5.0, 1.0]     # m, world
      velocity: [0.0, 0.0, 0.0]       # m/s, world
      orientation: [0.0, 0.0, 0.0, 1.0]  # (x, y, z, w), body FLU -> world
      angular_velocity: [0.0, 0.0, 0.0]  # rad/s, body FLU

    control_rate: 500.0               # Hz: control period of the loop (pose rate in lockstep)
    plant_rate: 1000.0                # Hz: RK4 step of the plant (>= control_rate)
    reference_rate: 25.0              # Hz: between samples the controller evaluates the
                                      # reference by its Taylor polynomial to snap (1e-8 m off)
    lookahead: 0.08                   # s: >= one reference period + clock_decimation periods
    clock_decimation: 5               # /clock every 5th step (the nodes only need it for timers)
    imu_rate: 500.0                   # Hz
    duration: 40.0                    # s of simulated time for the demo
