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
#: the plant simulator's ground truth (free-running mode), under its node name
GROUND_TRUTH_TOPIC = "~/ground_truth"
DIAGNOSTICS_TOPIC = "/diagnostics"
ROSOUT_TOPIC = "/rosout"


def node_topic(node: str, relative: str) -> str:
    """The absolute name of a node's relative topic, e.g. ("adaptive_controller", "~/signals") ->
    "/adaptive_controller/signals" (the node's name with or without its leading slash)."""
    return f"/{node.strip('/')}/{relative.removeprefix('~/')}"


def shell_assignments(controller: str = "adaptive_controller") -> str:
    """The names as shell variable assignments, for the run scripts: eval "$(python -m ...topic_names)"."""
    names = {
        "CLOCK_TOPIC": CLOCK_TOPIC,
        "JOINT_STATES_TOPIC": JOINT_STATES_TOPIC,
        "WRENCH_TOPIC": WRENCH_TOPIC,
        "REFERENCE_TOPIC": REFERENCE_TOPIC,
        "COMMAND_TOPIC": COMMAND_TOPIC,
        "CONTROLLER_ESTIMATES_TOPIC": node_topic(controller, ESTIMATES_TOPIC),
        "CONTROLLER_SIGNALS_TOPIC": node_topic(controller, SIGNALS_TOPIC),
    }
    return "\n".join(f"{name}={value}" for name, value in names.items())


if __name__ == "__main__":
    print(shell_assignments())
