from setuptools import find_packages, setup

PACKAGE = "exo_estimation"

# Executables: `ros2 run exo_estimation <name>` (installed to install/exo_estimation/lib/exo_estimation/<name>).
CONSOLE_SCRIPTS: list[str] = [
    "gait_state_node = exo_estimation.nodes.gait_state_node:main",
    "estimator_node = exo_estimation.nodes.estimator_node:main",
]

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
    maintainer="exo-stack maintainers",
    maintainer_email="maintainers@exo-stack.org",
    description="Gait-state machine, whole-exoskeleton interaction-torque estimator and exoskeleton model (WECC).",
    license="Apache-2.0",
    entry_points={"console_scripts": CONSOLE_SCRIPTS},
)
