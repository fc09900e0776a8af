"""The repository keeps the shape a ROS 2 engineer expects (issue 2, point 1), and the core/node split holds."""

import ast
import configparser
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PY_PACKAGES = ["exo_estimation", "exo_control", "exo_fes", "exo_hw_can", "exo_sim"]
ALL_PY = {p: ROOT / p for p in PY_PACKAGES} | {"exo_tools": ROOT / "ros_ws/src/exo_tools"}


def test_top_level_layout():
    for d in ["ros_ws", "exo_msgs", *PY_PACKAGES, "config", "tests", "README.md"]:
        assert (ROOT / d).exists(), d
    for p in ["exo_msgs", *PY_PACKAGES, "config"]:
        link = ROOT / "ros_ws/src" / p
        assert link.is_symlink() and link.resolve() == (ROOT / p).resolve(), f"ros_ws/src/{p} must link to ../../{p}"


@pytest.mark.parametrize("name", sorted(ALL_PY))
def test_ament_python_package_shape(name):
    pkg = ALL_PY[name]
    xml = ET.parse(pkg / "package.xml").getroot()
    assert xml.findtext("name") == name
    assert xml.find("export/build_type").text == "ament_python"
    assert "@" in xml.find("maintainer").get("email")
    cfg = configparser.ConfigParser()
    cfg.read(pkg / "setup.cfg")
    assert cfg["develop"]["script_dir"] == f"$base/lib/{name}"
    assert cfg["install"]["install_scripts"] == f"$base/lib/{name}"
    assert (pkg / "resource" / name).is_file()
    assert (pkg / name / "core" / "__init__.py").is_file() and (pkg / name / "nodes" / "__init__.py").is_file()


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    mods: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            mods.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            mods.add(node.module.split(".")[0])
    return mods


@pytest.mark.parametrize("name", sorted(ALL_PY))
def test_cores_never_import_rclpy(name):
    core = ALL_PY[name] / name / "core"
    offenders = [str(f.relative_to(ROOT)) for f in core.rglob("*.py") if "rclpy" in _imports(f)]
    assert offenders == [], f"core modules must be pure Python (no rclpy): {offenders}"


def test_dependencies_flow_one_way():
    """exo_msgs <- estimation <- control/fes; sim and hardware bridge are peers that import neither."""
    forbidden = {
        "exo_estimation": {"exo_control", "exo_fes", "exo_sim", "exo_hw_can"},
        "exo_sim": {"exo_estimation", "exo_control", "exo_fes", "exo_hw_can"},
        "exo_hw_can": {"exo_estimation", "exo_control", "exo_fes"},
    }
    for pkg, bad in forbidden.items():
        for f in (ROOT / pkg / pkg).rglob("*.py"):
            hit = _imports(f) & bad
            assert not hit, f"{f.relative_to(ROOT)} imports {hit}"


def test_messages_document_units_and_conventions():
    for msg in (ROOT / "exo_msgs/msg").glob("*.msg"):
        text = msg.read_text()
        assert text.lstrip().startswith("#"), f"{msg.name} needs a header comment"
        fields = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#") and "=" not in ln]
        float_fields = [ln for ln in fields if ln.split()[0].startswith("float64")]
        undocumented = [ln for ln in float_fields if "#" not in ln]
        assert not undocumented, f"{msg.name}: numeric fields need a unit/meaning comment: {undocumented}"


def test_build_output_is_ignored():
    ignore = (ROOT / ".gitignore").read_text()
    for d in ["ros_ws/build/", "ros_ws/install/", "ros_ws/log/", ".venv/"]:
        assert d in ignore
