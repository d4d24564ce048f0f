"""Each package is an ament_python package whose executables colcon installs under
lib/<pkg>/, so that `ros2 run <pkg> <exe>` finds them."""
import ast
import configparser
import importlib
import os
import shutil
import signal
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["ubhand_description", "node_support", "supervisor", "daq_bridge", "ubhand_control",
            "tendon_sim", "ubhand_bringup"]
# Packages of pure cores and their nodes; the bring-up package only wires them.
CORE_PACKAGES = [p for p in PACKAGES if p != "ubhand_bringup"]
EXECUTABLES = {
    "supervisor": {"supervisor", "recorder"},
    "daq_bridge": {"daq_bridge"},
    "ubhand_control": {"kinematics", "joint_control", "trajectory", "glove", "dlr_identify",
                       "robot_state", "glove_emulator", "element_identification"},
    "ubhand_bringup": {"chain", "tasks", "demo", "dlr_demo", "hand_demo", "two_link_demo",
                       "identification_demo"},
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


@pytest.fixture(scope="module")
def install_space(tmp_path_factory):
    """The workspace built by colcon, as a ROS 2 user builds it."""
    if COLCON is None:
        pytest.skip("colcon is not installed here")
    base = tmp_path_factory.mktemp("colcon")
    subprocess.run([COLCON, "--log-base", str(base / "log"), "build", "--base-paths",
                    str(ROOT / "src"), "--build-base", str(base / "build"),
                    "--install-base", str(base / "install")], check=True, cwd=base,
                   capture_output=True)
    return base / "install"


def test_colcon_build_installs_each_executable_under_lib(install_space):
    for package, executables in EXECUTABLES.items():
        for exe in executables:
            assert (install_space / package / "lib" / package / exe).is_file()


def test_colcon_installs_the_configs_under_share(install_space):
    share = install_space / "ubhand_bringup" / "share" / "ubhand_bringup" / "config"
    installed = {p.name for p in share.glob("*.yaml")}
    assert installed == {p.name for p in (ROOT / "config").glob("*.yaml")}


def _sourced_environment(install_space) -> dict:
    """What `source install/setup.bash` gives a shell: every package prefix on
    AMENT_PREFIX_PATH and its site-packages on PYTHONPATH (the repository is not)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "AMENT_PREFIX_PATH")}
    prefixes = [install_space / package for package in PACKAGES]
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(map(str, prefixes))
    site = f"lib/python{sys.version_info.major}.{sys.version_info.minor}/site-packages"
    env["PYTHONPATH"] = os.pathsep.join(str(prefix / site) for prefix in prefixes)
    return env


def test_a_node_runs_from_the_install_space_started_in_another_directory(install_space,
                                                                          tmp_path):
    """The plant, started outside the repository with the installed parameters file,
    finds its channel map (a relative path in that file) under share/ and reports."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    params = install_space / "ubhand_bringup" / "share" / "ubhand_bringup" / "config"
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    plant = install_space / "tendon_sim" / "lib" / "tendon_sim" / "plant"
    process = subprocess.Popen([str(plant), "--ros-args", "--params-file",
                                str(params / "dlr_joint.yaml")], cwd=elsewhere,
                               env=_sourced_environment(install_space),
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    context = Context()
    rclpy.init(context=context)
    heard = []
    try:
        node = rclpy.create_node("install_probe", context=context)
        node.create_subscription(DiagnosticArray, "diagnostics",
                                 lambda msg: heard.extend(s.name for s in msg.status), 10)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        for _ in range(600):                     # bounded: at most about 60 s
            if any(name.startswith("plant") for name in heard) or process.poll() is not None:
                break
            executor.spin_once(timeout_sec=0.1)
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
        try:
            output, _ = process.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            process.kill()
            output, _ = process.communicate()
    assert any(name.startswith("plant") for name in heard), output[-2000:]
    assert process.returncode == 0, output[-2000:]
