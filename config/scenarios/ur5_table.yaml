# A UR5 presses its tool on a table with a varying 20 N while tracing a circle at tool-down
# orientation; friction mu = 0.3; a 1.5 kg payload on the wrist that the controller does not
# know (it estimates the wrist link's 10 inertial parameters, the rest of the arm is known).
# ROS 2 parameter file, read by the in-process runner and the ROS nodes alike
# (docs/robots.md). The URDF is example-robot-data's UR5 (BSD), a pinned pip dependency.
/**:
  ros__parameters:
    sample_time: 0.005
    joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
    robot:
      model: urdf
      description_file: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
      tool_frame: tool0
      coordinates: pose
      parameters: [wrist_3_link]          # beta_E: the wrist link with whatever it carries
      orientation_reference: [3.141592653589793, 0.0, 0.0]   # tool z axis pointing down
    surface:
      type: plane                          # the table top, z = 0.1 m
      point: [0.45, 0.1, 0.1]
      normal: [0.0, 0.0, 1.0]
      tangent: [1.0, 0.0, 0.0]
    task:
      constraint_coordinates: [r_f]
      motion_coordinates: [along_x, along_y, roll, pitch, yaw]   # t1 . (p - o), t2 . (p - o), tool angles
    sensor:
      frame_id: tool0
plant_sim:
  ros__parameters:
    parameters_source: description        # true beta: the URDF's inertias with the payload
    payload:
      link: wrist_3_link
      mass: 1.5
      center_of_mass: [0.0, 0.11, 0.0]
      inertia: [0.002, 0.0, 0.0, 0.002, 0.0, 0.002]
    friction: [0.3]
    substeps: 1
    elbow: seed
    initial_joint_guess: [0.0, -1.2, 2.1, -2.4, -1.57, -1.5]
    initial_motion: [0.05, 0.0, 0.0, 0.0, 0.0]
    initial_motion_velocity: [0.0, 0.07853981633974483, 0.0, 0.0, 0.0]
    initial_normal_force: [-20.0]
    driver:
      on_command_loss: hold               # a gravity-loaded arm must not go limp (free_running, realtime)
    effort_limits: [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
    sensing:
      position_bias: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      force_bias: [0.0, 0.0, 0.0]
trajectory:
  ros__parameters:
    motion:                                # a circle of radius 5 cm every 4 s about the table point
      along_x: {offset: 0.0, amplitudes: [0.05], frequencies: [1.5707963267948966], phases: [0.0]}
      along_y: {offset: 0.0, amplitudes: [0.05], frequencies: [1.5707963267948966], phases: [-1.5707963267948966]}
      roll: {offset: 0.0, amplitudes: [0.0], frequencies: [0.0], phases: [0.0]}
      pitch: {offset: 0.0, amplitudes: [0.0], frequencies: [0.0], phases: [0.0]}
      yaw: {offset: 0.0, amplitudes: [0.0], frequencies: [0.0], phases: [0.0]}
    force:
      r_f: {offset: -20.0, amplitudes: [5.0], frequencies: [3.141592653589793], phases: [-1.5707963267948966]}
adaptive_controller:
  ros__parameters:
    force_gain: [0.02]
    force_feedback_gain: [0.0]
    motion_error_gain: [50.0, 50.0, 50.0, 50.0, 50.0]
    position_gain: [5000.0, 5000.0, 200.0, 200.0, 20.0]
    tracking_gain: [500.0, 500.0, 500.0, 20.0, 20.0, 2.0]
    parameter_adaptation_gain: [5.0, 5.0, 5.0, 5.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0]
    friction_adaptation_gain: [5.0]
    initial_parameters_source: description   # the URDF as given: no payload
    estimated_parameters: [true, true, true, true, true, true, true, true, true, true, false]
    parameter_lower_bound: [-.inf, -.inf, -.inf, -.inf, -.inf, -.inf, -.inf, -.inf, -.inf, -.inf, -.inf]
    parameter_upper_bound: [.inf, .inf, .inf, .inf, .inf, .inf, .inf, .inf, .inf, .inf, .inf]
    initial_friction: [0.0]
    known_friction: [0.3]
    safety:
      safe_torque: gravity                # the safe state holds the arm up (zero torque would drop it)
    limits:
      torque: [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
      torque_rate: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
experiment:
  ros__parameters:
    duration: 10.0
    divergence_threshold: 50.0
