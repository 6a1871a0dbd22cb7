"""Plant simulator node: the core's simulated plant behind the standard robot interface.

Publishes /joint_states (position, velocity, effort = applied torque) and /ft_sensor/wrench
(what a wrist sensor reads), and /clock where the mode has one; applies the torques of
/effort_controller/commands (ros2_control forward-command order: the ``joints`` parameter).
Every command is validated first (size, finite, within ``effort_limits``): a bad one is
refused, counted and logged, and the plant goes on with what it applied.

``mode`` picks the driver: lockstep or realtime (``sampled_driver``: one sample per command,
or the wall clock with a zero-order hold, brakes on until the first command), or
free_running (``free_running_driver``: a real robot's driver on its own clock and rates).

Sensing (``sensing.*``, off by default; the core's sensing.SensorChain): in every mode the
joint states and wrenches pass through the sensor chain (bias, noise, delay in samples of
their own stream with honest stamps, dropped messages). ``~/tare_wrench`` (std_srvs/Trigger)
zeroes the force sensor at the present load, as a real sensor's tare does; its reply says
what true load was on the sensor then.
"""

from __future__ import annotations

from std_srvs.srv import Trigger

from adaptive_force_control.configuration.nodes import PLANT_NODE
from adaptive_force_control.configuration.plant_schema import PLANT_NODE_SCHEMA
from adaptive_force_control_ros.nodes.free_running_driver import FreeRunningDriver
from adaptive_force_control_ros.nodes.node_runtime import StoppableNode, run_node
from adaptive_force_control_ros.nodes.ros_parameters import declare_and_validate
from adaptive_force_control_ros.nodes.sampled_driver import SampledDriver
from adaptive_force_control_ros.nodes.simulator_driver import SimulatorDriver

#: the force sensor's tare (std_srvs/Trigger; relative name)
TARE_SERVICE = "~/tare_wrench"


class PlantSimNode(StoppableNode):
    def __init__(self) -> None:
        super().__init__(PLANT_NODE)
        self.params = declare_and_validate(self, PLANT_NODE, PLANT_NODE_SCHEMA)
        driver = FreeRunningDriver if self.params["mode"] == "free_running" else SampledDriver
        self.driver: SimulatorDriver = driver(self, self.params)
        self.create_service(Trigger, TARE_SERVICE, self.on_tare)

    def on_tare(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Tare the simulated force sensor at the plant's present load; the reply names that load."""
        response.success = True
        response.message = self.driver.sensors.tare()
        self.get_logger().info(f"{TARE_SERVICE}: {response.message}")
        return response

    def close(self) -> None:
        """Write the driver's figures where asked."""
        self.driver.close()


def main(argv: list[str] | None = None) -> int:
    return run_node(PlantSimNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
