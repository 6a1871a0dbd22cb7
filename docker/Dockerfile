# The stack on the official ROS 2 Jazzy image, with the real ros2 CLI.
#
#   docker build -f docker/Dockerfile -t adaptive-force-control .
#   docker run --rm -v "$PWD/out:/ws/out" adaptive-force-control                 # baseline -> out/ros_baseline
#   docker run --rm -v "$PWD/out:/ws/out" adaptive-force-control ./run.sh --scenario config/scenarios/gf_0p5.yaml
#   docker run --rm adaptive-force-control ./test.sh                              # the test suite
#
# It mirrors what ./run.sh does on a machine without ROS: a venv for the Python
# dependencies (here with the system site packages, so rclpy and the messages come from
# /opt/ros/jazzy instead of PyPI), then colcon build of ros2_ws, then ros2 run of each node.
FROM ros:jazzy

# gcc and the Python headers: the install step builds the core's kernels into an ahead-of-time library
RUN apt-get update \
    && apt-get install -y --no-install-recommends python3-venv python3-pip gcc python3-dev \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /ws
COPY . /ws
SHELL ["/bin/bash", "-c"]

# With ros2 on PATH, scripts/venv.sh makes a --system-site-packages venv and installs only
# requirements.txt (numpy, matplotlib, mcap, rosbags, pytest, colcon, ...) and the project's two packages, editable.
RUN source /opt/ros/jazzy/setup.bash \
    && source scripts/venv.sh && ensure_venv \
    && cd ros2_ws && colcon build

ENTRYPOINT ["/bin/bash", "-c", "source /opt/ros/jazzy/setup.bash && exec \"$@\"", "--"]
CMD ["./run.sh"]
