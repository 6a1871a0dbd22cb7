from setuptools import find_packages, setup

PACKAGE = "adaptive_force_control_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Adaptive force control maintainers",
    maintainer_email="maintainers@adaptive-force-control.dev",
    description="ROS 2 nodes of the Yao-Tomizuka adaptive motion and force controller",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            f"plant_sim = {PACKAGE}.nodes.plant_sim_node:main",
            f"trajectory = {PACKAGE}.nodes.trajectory_node:main",
            f"adaptive_controller = {PACKAGE}.nodes.controller_node:main",
            f"recorder = {PACKAGE}.bags.recorder_node:main",
            f"composed_stack = {PACKAGE}.nodes.composed:main",
            f"player = {PACKAGE}.replay.player_node:main",
            f"analyze_bag = {PACKAGE}.analysis.analyze_bag:main",
        ],
    },
)
