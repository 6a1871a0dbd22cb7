"""The interface contract's topic names, importable without ROS (the bag tools use them too)."""

CLOCK_TOPIC = "/clock"
JOINT_STATES_TOPIC = "/joint_states"
WRENCH_TOPIC = "/ft_sensor/wrench"
REFERENCE_TOPIC = "/reference"
COMMAND_TOPIC = "/effort_controller/commands"
PARAMETER_EVENTS_TOPIC = "/parameter_events"
#: relative names: they land under the controller's node name, e.g. /adaptive_controller/estimates
ESTIMATES_TOPIC = "~/estimates"
SIGNALS_TOPIC = "~/signals"
