# Figs. 12-13 case (iii): G_f = 1, which the paper reports going unstable near t = 0.8 s.
# ROS 2 parameter file: read by the in-process runner and by the ROS nodes alike.
# Every parameter not given here takes its default, which is the paper's baseline
# (Section 4): SCARA of (40), semicircle R = 0.2 m with mu = 0.2, r_pd and f_nd of the
# paper, K_f = 0.02, G_f = 0, D = 50, K_p = 5000, K_s = diag(500, 500),
# Gamma_beta = diag(150, 150, 150), Gamma_mu = 5, T = 5 ms. See docs/configuration.md.
adaptive_controller:
  ros__parameters:
    force_feedback_gain: [1.0]
