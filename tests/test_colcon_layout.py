"""Each package is an ament_python package whose executables colcon installs under
lib/<pkg>/, so that `ros2 run <pkg> <exe>` finds them."""
import ast
import configparser
import importlib
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["ubhand_description", "node_support", "supervisor", "daq_bridge", "tendon_sim",
            "ubhand_control", "ubhand_bringup"]
# Packages of pure cores and their nodes; the bring-up package only wires them.
CORE_PACKAGES = [p for p in PACKAGES if p != "ubhand_bringup"]
EXECUTABLES = {
    "supervisor": {"supervisor", "recorder"},
    "daq_bridge": {"daq_bridge"},
    "ubhand_control": {"kinematics", "joint_control", "trajectory", "glove", "dlr_identify"},
    "ubhand_bringup": {"dlr_demo", "hand_demo"},
    "node_support": set(),
    "tendon_sim": {"plant", "sim2real"},
    "ubhand_description": {"ubhand_urdf"},
}


def console_scripts(package):
    tree = ast.parse((ROOT / "src" / package / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == "console_scripts":
                    return [ast.literal_eval(v) for v in value.elts]
    return []


@pytest.mark.parametrize("package", PACKAGES)
def test_package_files_tell_colcon_to_install_executables_under_lib(package):
    base = ROOT / "src" / package
    manifest = ET.parse(base / "package.xml").getroot()
    assert manifest.get("format") == "3"
    assert manifest.findtext("name") == package
    assert manifest.find("export/build_type").text == "ament_python"
    config = configparser.ConfigParser()
    config.read(base / "setup.cfg")
    assert config["develop"]["script_dir"] == f"$base/lib/{package}"
    assert config["install"]["install_scripts"] == f"$base/lib/{package}"
    assert (base / "resource" / package).is_file()
    if package in CORE_PACKAGES:
        assert (base / package / "core" / "__init__.py").is_file()
    assert (base / "test").is_dir()
    scripts = dict(entry.replace(" ", "").split("=") for entry in console_scripts(package))
    assert set(scripts) == EXECUTABLES[package]
    for target in scripts.values():
        module, function = target.split(":")
        assert callable(getattr(importlib.import_module(module), function))


def test_package_dependencies_name_only_packages_of_the_workspace_or_ros():
    for package in PACKAGES:
        manifest = ET.parse(ROOT / "src" / package / "package.xml").getroot()
        for dep in manifest.iter("exec_depend"):
            if dep.text in PACKAGES:
                assert PACKAGES.index(dep.text) < PACKAGES.index(package), (package, dep.text)


COLCON = shutil.which("colcon", path=str(Path(sys.executable).parent)) or shutil.which("colcon")


@pytest.mark.skipif(COLCON is None, reason="colcon is not installed here")
def test_colcon_build_installs_each_executable_under_lib(tmp_path):
    subprocess.run([COLCON, "--log-base", str(tmp_path / "log"), "build", "--base-paths",
                    str(ROOT / "src"), "--build-base", str(tmp_path / "build"),
                    "--install-base", str(tmp_path / "install")], check=True, cwd=tmp_path)
    for package, executables in EXECUTABLES.items():
        for exe in executables:
            assert (tmp_path / "install" / package / "lib" / package / exe).is_file()
