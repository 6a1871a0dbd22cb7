# Baseline of Section 4 (Figs. 2-9): K_f = 0.02, G_f = 0, with adaptation.
# ROS 2 parameter file: read by the in-process runner and by the ROS nodes alike.
# Every parameter not given here takes its default, which is the paper's baseline
# (Section 4): SCARA of (40), semicircle R = 0.2 m with mu = 0.2, r_pd and f_nd of the
# paper, K_f = 0.02, G_f = 0, D = 50, K_p = 5000, K_s = diag(500, 500),
# Gamma_beta = diag(150, 150, 150), Gamma_mu = 5, T = 5 ms. See docs/configuration.md.
/**:
  ros__parameters:
    sample_time: 0.005
    joints: [joint1, joint2]
    robot:
      model: scara
      link_lengths: [0.36, 0.24]
      base_position: [-0.5, 0.0]     # x = l1 C1 + l2 C12 - d with d = 0.5 m
    surface:
      type: semicircle
      radius: 0.2
    task:
      constraint_coordinates: [r_f]
      motion_coordinates: [r_p]
plant_sim:
  ros__parameters:
    parameters: [0.363, 0.353, 3.694]   # true beta
    friction: [0.2]                     # true mu
    substeps: 1
    initial_motion: [-0.20943951023931953]   # r_pd(0) = -R pi/3
    initial_motion_velocity: [0.0]
    elbow: up
    initial_normal_force: [0.0]
    unilateral_contact: true
trajectory:
  ros__parameters:
    motion:
      r_p:                               # r_pd = -(R pi/6)(1 + cos(0.5 pi t))
        offset: -0.10471975511965977
        amplitudes: [-0.10471975511965977]
        frequencies: [1.5707963267948966]
        phases: [0.0]
    force:
      r_f:                               # f_nd = -15 + 5 cos(pi t)
        offset: -15.0
        amplitudes: [5.0]
        frequencies: [3.141592653589793]
        phases: [0.0]
adaptive_controller:
  ros__parameters:
    force_gain: [0.02]
    force_feedback_gain: [0.0]
    motion_error_gain: [50.0]
    position_gain: [5000.0]
    tracking_gain: [500.0, 500.0]
    parameter_adaptation_gain: [150.0, 150.0, 150.0]
    friction_adaptation_gain: [5.0]
    initial_parameters: [0.18, 0.18, 1.8]
    estimated_parameters: [true, true, true]
    initial_friction: [0.0]
    adaptation: true
    friction_compensation: estimated
    sign_at_rest: zero
experiment:
  ros__parameters:
    duration: 10.0
    divergence_threshold: 50.0
