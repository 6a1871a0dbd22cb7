# The paper's baseline of Section 4 (Figs. 2-9) on the SCARA's URDF twin
# (src/adaptive_force_control/robots/scara.urdf) through pinocchio instead of the analytic
# model of (40): beta is given as the paper's three combinations of the URDF's inertial
# parameters, so the controller, its gains and the results are those of baseline.yaml
# (to rounding; tests/test_robot_scenarios.py). See docs/robots.md.
/**:
  ros__parameters:
    sample_time: 0.005
    joints: [joint1, joint2]
    robot:
      model: urdf
      description_file: package://adaptive_force_control/robots/scara.urdf
      tool_frame: tool
      coordinates: planar
      parameters: ["0.36*link2.mx", "link2.Izz", "link1.Izz + 0.1296*link2.m + link2.Izz"]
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
