from setuptools import find_packages, setup

PACKAGE = "adaptive_force_control"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/robots", ["robots/scara.urdf"]),
    ],
    install_requires=["setuptools", "numpy", "pyyaml", "matplotlib"],
    zip_safe=True,
    maintainer="Adaptive force control maintainers",
    maintainer_email="maintainers@adaptive-force-control.dev",
    description="ROS-free core of the Yao-Tomizuka adaptive motion and force controller",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            f"experiment = {PACKAGE}.runners.cli:main",
        ],
    },
)
