# K_f x G_f on the paper's baseline, over its 10 s (Section 4 uses K_f = 0, 0.02, 0.04 and
# G_f = 0, 0.5, 1). Property 6 bounds K_f below 0.110 (1 + G_f) on this path, so every cell is
# accepted; measured: G_f = 1 loses contact for K_f <= 0.02 (t = 1.1-1.4 s), and K_f = 0.1 with
# G_f <= 0.25 at the motion reversal of t = 4 s.
#   ./run.sh --sweep config/sweeps/force_gains.yaml      (30 cells, about 25 s on 2 cores)
name: force_gains
description: force gain K_f against proportional force feedback G_f, baseline scenario
scenario: ../scenarios/baseline.yaml
duration: 10.0
metric: rms_e_f
grid:
  adaptive_controller.force_gain: [0.0, 0.02, 0.04, 0.06, 0.08, 0.1]
  adaptive_controller.force_feedback_gain: [0.0, 0.25, 0.5, 0.75, 1.0]
