from setuptools import find_packages, setup

PACKAGE = "exo_hw_can"

# Executables: `ros2 run exo_hw_can <name>` (installed to install/exo_hw_can/lib/exo_hw_can/<name>).
CONSOLE_SCRIPTS: list[str] = [
    "can_bridge_node = exo_hw_can.nodes.can_bridge_node:main",
    "drive_emulator = exo_hw_can.nodes.drive_emulator:main",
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
    description="CANopen bridge to the CiA 402 drives and sensors of the exoskeleton, with an emulated drive network.",
    license="Apache-2.0",
    entry_points={"console_scripts": CONSOLE_SCRIPTS},
)
