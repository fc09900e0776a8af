from setuptools import find_packages, setup

PACKAGE = "exo_fes"

# Executables: `ros2 run exo_fes <name>` (installed to install/exo_fes/lib/exo_fes/<name>).
CONSOLE_SCRIPTS: list[str] = [
    "fes_controller_node = exo_fes.nodes.fes_controller_node:main",
    "stim_allocator_node = exo_fes.nodes.stim_allocator_node:main",
    "fes_evaluate = exo_fes.nodes.fes_evaluate:main",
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
    description="Hybrid FES controllers and the stimulator allocator with its output safety layer.",
    license="Apache-2.0",
    entry_points={"console_scripts": CONSOLE_SCRIPTS},
)
