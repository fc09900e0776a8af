from setuptools import find_packages, setup

PACKAGE = "exo_control"

# Executables: `ros2 run exo_control <name>` (installed to install/exo_control/lib/exo_control/<name>).
CONSOLE_SCRIPTS: list[str] = [
    "wecc_node = exo_control.nodes.wecc_node:main",
    "simplified_node = exo_control.nodes.simplified_node:main",
    "no_drive_node = exo_control.nodes.no_drive_node:main",
    "haptic_renderer_node = exo_control.nodes.haptic_renderer_node:main",
    "hot_path = exo_control.nodes.hot_path:main",
    "admittance_node = exo_control.nodes.admittance_node:main",
    "admittance_synthesize = exo_control.tools.admittance_synthesize:main",
    "admittance_sim_1dof = exo_control.tools.admittance_sim_1dof:main",
    "admittance_walk_eval = exo_control.tools.admittance_walk_eval:main",
    "wecc_experiment = exo_control.evaluation.cli:main",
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
    description=("Virtual-mass QP controller (WECC) with its baselines, haptic rendering,"
                 " admittance-shaping hip controller and hip/knee tracking loops."),
    license="Apache-2.0",
    entry_points={"console_scripts": CONSOLE_SCRIPTS},
)
