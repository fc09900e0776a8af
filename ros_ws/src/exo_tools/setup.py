from glob import glob

from setuptools import find_packages, setup

PACKAGE = "exo_tools"

# Executables: `ros2 run exo_tools <name>` (installed to install/exo_tools/lib/exo_tools/<name>).
CONSOLE_SCRIPTS: list[str] = [
    "launch = exo_tools.nodes.launch:cli",
    "record = exo_tools.nodes.record:main",
    "play = exo_tools.nodes.play:main",
    "heartbeat = exo_tools.nodes.heartbeat:main",
    "bag_info = exo_tools.nodes.bag_info:cli",
    "bag_recover = exo_tools.nodes.bag_info:recover_cli",
]

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/params", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="exo-stack maintainers",
    maintainer_email="maintainers@exo-stack.org",
    description="Workspace tooling: YAML launch-file runner and MCAP bag recorder/player.",
    license="Apache-2.0",
    entry_points={"console_scripts": CONSOLE_SCRIPTS},
)
