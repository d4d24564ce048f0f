"""The architecture's layering, read from the code's own imports: models shared from the
description, controllers free of the simulator, node plumbing outside the watchdog, pure
cores, and a package graph without a cycle whose every edge package.xml declares."""
import ast
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["ubhand_description", "node_support", "supervisor", "daq_bridge", "ubhand_control",
            "tendon_sim", "ubhand_bringup"]


def sources(package: str):
    """The package's modules, tests aside."""
    return sorted((ROOT / "src" / package / package).rglob("*.py"))


def imported(path: Path) -> set[str]:
    """Top-level names of the modules ``path`` imports (relative imports resolved to its
    own package)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            names.add(path.relative_to(ROOT / "src").parts[0] if node.level
                      else node.module.split(".")[0])
    return names


def package_imports(package: str) -> set[str]:
    return {name for path in sources(package) for name in imported(path)
            if name in PACKAGES and name != package}


@pytest.mark.parametrize("package, forbidden", [
    ("ubhand_control", "tendon_sim"),           # the same controllers run on the board
    ("ubhand_control", "supervisor"),
    ("daq_bridge", "supervisor"),
    ("tendon_sim", "supervisor"),
    ("ubhand_description", "rclpy"),
])
def test_a_package_does_not_import_what_its_layer_must_not_see(package, forbidden):
    offenders = [str(p.relative_to(ROOT)) for p in sources(package) if forbidden in imported(p)]
    assert offenders == []


def imported_modules(path: Path) -> set[str]:
    """Full names of the absolute imports of ``path``."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and not node.level:
            names.add(node.module)
    return names


def test_no_core_module_imports_rclpy_or_the_node_plumbing():
    """A core may use node_support's own pure core (loop timing, the bag layout)."""
    def plumbing(module):
        return module.split(".")[0] == "rclpy" or (
            module.split(".")[0] == "node_support" and not module.startswith("node_support.core"))

    offenders = [str(p.relative_to(ROOT)) for package in PACKAGES for p in sources(package)
                 if "core" in p.relative_to(ROOT / "src" / package).parts
                 and any(plumbing(m) for m in imported_modules(p))]
    assert offenders == []


def test_the_package_graph_has_no_cycle():
    edges = {package: package_imports(package) for package in PACKAGES}
    done, path = set(), []

    def visit(package):
        assert package not in path, " -> ".join(path + [package])
        if package in done:
            return
        path.append(package)
        for dependency in sorted(edges[package]):
            visit(dependency)
        path.pop()
        done.add(package)

    for package in PACKAGES:
        visit(package)


@pytest.mark.parametrize("package", PACKAGES)
def test_package_xml_declares_every_workspace_package_imported(package):
    manifest = ET.parse(ROOT / "src" / package / "package.xml").getroot()
    declared = {dep.text for dep in manifest.iter("exec_depend")}
    assert package_imports(package) <= declared, package_imports(package) - declared


# The rosdep key of each third-party module the packages import: rosdep's own keys where
# a system package exists, else the project's pip keys (rosdep/tendon_robots.yaml).
ROSDEP_KEYS = {"numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml",
               "sympy": "python3-sympy", "serial": "python3-serial",
               "matplotlib": "python3-matplotlib", "numba": "python3-numba-pip",
               "mcap": "python3-mcap-pip", "mcap_ros2": "python3-mcap-ros2-support-pip"}
ROS_PACKAGES = {"rclpy", "builtin_interfaces", "rcl_interfaces", "std_msgs", "std_srvs",
                "sensor_msgs", "diagnostic_msgs", "rosgraph_msgs", "geometry_msgs",
                "trajectory_msgs"}


@pytest.mark.parametrize("package", PACKAGES)
def test_package_xml_declares_every_library_imported_by_its_rosdep_key(package):
    import sys

    manifest = ET.parse(ROOT / "src" / package / "package.xml").getroot()
    declared = {dep.text for dep in manifest.iter("exec_depend")}
    modules = {name for path in sources(package) for name in imported(path)
               if name not in sys.stdlib_module_names and name not in PACKAGES}
    unknown = modules - set(ROSDEP_KEYS) - ROS_PACKAGES
    assert not unknown, f"no rosdep key known for {unknown}: add one to ROSDEP_KEYS"
    needed = {ROSDEP_KEYS.get(m, m) for m in modules}
    assert needed <= declared, needed - declared


def test_the_projects_pip_keys_are_defined_in_its_rosdep_file():
    import yaml

    defined = yaml.safe_load((ROOT / "rosdep" / "tendon_robots.yaml").read_text())
    pip_keys = {key for key in ROSDEP_KEYS.values() if key.endswith("-pip")}
    assert pip_keys <= set(defined)
    for key in pip_keys:
        assert defined[key]["ubuntu"]["pip"]["packages"]
