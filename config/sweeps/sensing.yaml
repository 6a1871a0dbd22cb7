# Force-sensor noise x measurement delay on the baseline, 10 s (docs/robustness.md, table b1):
# a delay of two samples (10 ms) loses contact within 0.25 s, noise alone is benign at G_f = 0.
#   ./run.sh --sweep config/sweeps/sensing.yaml          (16 cells, about 10 s on 2 cores)
name: sensing
description: wrench noise std (N) against the sensor delay (samples), baseline scenario
scenario: ../scenarios/baseline.yaml
duration: 10.0
metric: rms_e_f
grid:
  plant_sim.sensing.force_noise: [0.0, 0.1, 1.0, 3.0]
  plant_sim.sensing.delay: [0, 1, 2, 3]
