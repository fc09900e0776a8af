from setuptools import find_packages, setup

PACKAGE = "exo_sim"

# Executables: `ros2 run exo_sim <name>` (installed to install/exo_sim/lib/exo_sim/<name>).
CONSOLE_SCRIPTS: list[str] = [
    "sim_node = exo_sim.nodes.sim_node:main",
    "plot_gait_cycle = exo_sim.nodes.plot_gait_cycle:main",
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
    description="Simulator of the exoskeleton, the human and the FES muscles that replaces the hardware behind the "
                "same topics.",
    license="Apache-2.0",
    entry_points={"console_scripts": CONSOLE_SCRIPTS},
)
