"""Tuned defaults of the MuJoCo plant (docs/mujoco_plant.md), importable without MuJoCo."""

#: physics step (s)
DEFAULT_TIMESTEP = 0.0005
#: radius of the probe sphere at the tool point (m)
DEFAULT_PROBE_RADIUS = 0.005
#: soft-contact parameters of the normal and of the friction rows, and the impedance
DEFAULT_SOLREF = (0.02, 1.0)
DEFAULT_SOLREFFRICTION = (0.2, 1.0)
DEFAULT_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)
#: physics steps without contact before the plant reports contact loss
DEFAULT_MAX_LOST_CONTACT_STEPS = 20
