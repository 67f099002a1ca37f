"""Vendor URDFs as they ship: massless frames, continuous joints, locked and mimic joints, meshes,
xacro; and Pinocchio's robot collection (example-robot-data, the optional extra ``robctl[robots]``).

The hand-written URDF below has what vendor files have: a massless root link, a ``continuous`` first joint, a
massless flange and TCP on fixed joints, two prismatic gripper fingers (the second a ``mimic`` of the first) and
mesh paths (``package://`` and absolute) that do not exist. The collection tests skip with a reason where
example-robot-data is not installed (CI installs ``.[test,robots]``).
"""

from __future__ import annotations

import json
import shutil
import sys

import h5py
import numpy as np
import pytest
import yaml

from robctl.errors import SpecError
from robctl.experiment import build_experiment
from robctl.identification.data import resolve_data_robot
from robctl.robot_collection import COLLECTION, collection_dir
from robctl.robots import load_robot, parse_robot_ref
from robctl.runner import run_loaded
from robctl.spec import load_spec

MESH = '<geometry><mesh filename="{}"/></geometry>'
VISUALS = (
    "<visual>" + MESH.format("package://nowhere_description/meshes/{0}.dae") + "</visual>"
    "<collision>" + MESH.format("/nonexistent/meshes/{0}.stl") + "</collision>"
)


def _link(name: str, mass: float | None, inertia: float = 0.0, com: str = "0 0 0") -> str:
    inertial = (
        ""
        if mass is None
        else (
            f'<inertial><origin xyz="{com}" rpy="0 0 0"/><mass value="{mass}"/>'
            f'<inertia ixx="{inertia}" ixy="0" ixz="0" iyy="{inertia}" iyz="0" izz="{inertia}"/></inertial>'
        )
    )
    return f'<link name="{name}">{inertial}{VISUALS.format(name)}</link>'


def vendor_urdf(link2_mass: float = 2.0, flange: str = "") -> str:
    """A two-joint arm with a gripper, written as vendors write them."""
    return f"""<?xml version="1.0"?>
<robot name="vendor">
  {_link("base", 0.0)}
  {_link("link1", 3.0, 0.02, "0 0 0.1")}
  {_link("link2", link2_mass, 0.01, "0.2 0 0")}
  {flange or _link("flange", 0.0)}
  {_link("tcp", 0.0)}
  {_link("finger1", 0.05, 1e-5)}
  {_link("finger2", 0.05, 1e-5)}
  <joint name="joint1" type="continuous">
    <parent link="base"/><child link="link1"/><origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit effort="40" velocity="2.0"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="20" velocity="2.0"/>
  </joint>
  <joint name="flange_joint" type="fixed"><parent link="link2"/><child link="flange"/><origin xyz="0.4 0 0"/></joint>
  <joint name="tcp_joint" type="fixed"><parent link="flange"/><child link="tcp"/><origin xyz="0.1 0 0"/></joint>
  <joint name="finger_joint1" type="prismatic">
    <parent link="flange"/><child link="finger1"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="100" velocity="0.2"/>
  </joint>
  <joint name="finger_joint2" type="prismatic">
    <parent link="flange"/><child link="finger2"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="100" velocity="0.2"/><mimic joint="finger_joint1"/>
  </joint>
  <transmission name="t1"><joint name="joint1"/></transmission>
</robot>
"""


LOCK = {"finger_joint1": 0.02, "finger_joint2": 0.02}


@pytest.fixture
def urdf(tmp_path):
    path = tmp_path / "vendor.urdf"
    path.write_text(vendor_urdf())
    return path


def test_vendor_urdf_loads_with_fingers_locked(urdf):
    robot = load_robot({"urdf": str(urdf), "lock": LOCK})
    assert robot.n == 2 and robot.joint_names == ["joint1", "joint2"]
    assert robot.model.nq == robot.model.nv == 2  # continuous: one angle, not (cos, sin)
    assert robot.readout.joint_types == {"joint1": "continuous", "joint2": "revolute"}
    assert robot.readout.locked == LOCK and robot.locked == LOCK
    assert robot.model.lowerPositionLimit[0] == -np.inf and robot.model.upperPositionLimit[0] == np.inf
    assert robot.model.upperPositionLimit[1] == 2.0
    assert list(robot.torque_limit) == [40.0, 20.0]
    # the massless flange and TCP and the locked fingers (0.05 kg each) join link2's body
    assert robot.theta_urdf[robot.body_slice("link2")][0] == pytest.approx(2.0 + 0.1)
    assert robot.theta_urdf[robot.body_slice("link1")][0] == pytest.approx(3.0)
    lines = "\n".join(robot.readout.lines())
    assert "joint1 (continuous)" in lines and "finger_joint1 = 0.02" in lines
    assert "massless links on fixed joints merged: flange (into joint2), tcp (into joint2)" in lines
    assert "fixed to the base" not in lines  # base is the root link, not a child of a fixed joint
    assert robot.n_params == 2 * 10 + 3 * 2


def test_locked_finger_position_moves_the_merged_centre_of_mass(urdf):
    """buildReducedModel adds the locked body's inertia at the locked position (m·c_y changes)."""
    closed = load_robot({"urdf": str(urdf), "lock": {"finger_joint1": 0.0, "finger_joint2": 0.0}})
    opened = load_robot({"urdf": str(urdf), "lock": LOCK})
    sl = closed.body_slice("link2")
    assert closed.theta_urdf[sl][2] == pytest.approx(0.0, abs=1e-12)  # fingers opposite: sum 0
    assert opened.theta_urdf[sl][0] == closed.theta_urdf[sl][0]  # same mass
    assert not np.allclose(opened.theta_urdf[sl][4:], closed.theta_urdf[sl][4:])  # other inertia


def test_mimic_joint_refused_unless_locked(urdf):
    with pytest.raises(SpecError, match="finger_joint2.*mimics 'finger_joint1'") as err:
        load_robot(str(urdf))
    assert err.value.path == "robot.lock"
    with pytest.raises(SpecError, match="finger_joint2.*mimics"):
        load_robot({"urdf": str(urdf), "lock": {"finger_joint1": 0.0}})


def test_mimic_locked_but_leader_free_is_a_prismatic_robot(urdf):
    robot = load_robot({"urdf": str(urdf), "lock": {"finger_joint2": 0.0}})
    assert robot.joint_names == ["joint1", "joint2", "finger_joint1"]
    assert robot.readout.joint_types["finger_joint1"] == "prismatic"


@pytest.mark.parametrize(
    ("lock", "key", "words"),
    [
        ({"finger_joint3": 0.0, "finger_joint2": 0.0}, "robot.lock.finger_joint3", "did you mean 'finger_joint"),
        ({"tcp_joint": 0.0, **LOCK}, "robot.lock.tcp_joint", "not a moving joint"),
        ({"finger_joint1": 0.5, "finger_joint2": 0.0}, "robot.lock.finger_joint1", "outside its URDF limits"),
    ],
)
def test_bad_lock_names_the_key(urdf, lock, key, words):
    with pytest.raises(SpecError, match=words) as err:
        load_robot({"urdf": str(urdf), "lock": lock})
    assert err.value.path == key


def test_moving_body_without_mass_refused_with_link_and_joint(tmp_path):
    path = tmp_path / "massless.urdf"
    path.write_text(vendor_urdf(link2_mass=0.0))
    with pytest.raises(SpecError, match=r"link 'link2'.*moves with joint 'joint2' \(revolute\)"):
        load_robot({"urdf": str(path), "lock": LOCK})


def test_massless_link_with_inertia_refused(tmp_path):
    path = tmp_path / "flange.urdf"
    path.write_text(vendor_urdf(flange=_link("flange", 0.0, 0.01)))
    with pytest.raises(SpecError, match="link 'flange'.*massless link must have zero inertia"):
        load_robot({"urdf": str(path), "lock": LOCK})


def test_moving_link_without_inertial_refused_after_merging(tmp_path):
    """A moving link with no <inertial> and nothing fixed to it gives a body with no mass."""
    text = vendor_urdf().replace(_link("link1", 3.0, 0.02, "0 0 0.1"), _link("link1", None))
    path = tmp_path / "noinertial.urdf"
    path.write_text(text)
    with pytest.raises(SpecError, match="body of joint 'joint1' \\(link 'link1'\\) has no mass"):
        load_robot({"urdf": str(path), "lock": LOCK})


def test_meshes_are_never_read(urdf):
    """The URDF's mesh files do not exist (package:// and absolute): the dynamics load all the same."""
    text = urdf.read_text()
    assert "package://nowhere_description" in text and "/nonexistent/meshes/" in text
    assert load_robot({"urdf": str(urdf), "lock": LOCK}).n == 2


def test_reference_forms():
    assert parse_robot_ref("planar2") == "planar2"
    ref = parse_robot_ref("{name: planar2, lock: {joint2: 0.1}}")  # --robot on the command line
    assert ref.name == "planar2" and ref.lock == {"joint2": 0.1}
    robot = load_robot(ref)
    assert robot.joint_names == ["joint1"] and robot.reference == {"name": "planar2", "lock": {"joint2": 0.1}}
    with pytest.raises(SpecError, match="exactly one of"):
        parse_robot_ref({"name": "planar2", "urdf": "x.urdf"})


def _spec(robot, trajectory: dict, duration: float = 0.3) -> dict:
    return {
        "name": "vendor",
        "seed": 0,
        "robot": robot,
        "nominal": "center",
        "plant": "center",
        "trajectory": {"kind": "sinusoid", "duration": duration, **trajectory},
        "sensors": {"dt": 0.001},
        "controller": {"kind": "computed_torque", "kp": 400, "kd": 40},
    }


def _tracks(spec_path, out_dir) -> tuple[str, float, int]:
    """Status, max |e| (rad or m) and joint count of a computed-torque run of a spec file."""
    [result] = run_loaded(load_spec(spec_path), out_dir)
    with h5py.File(result.path, "r") as f:
        err = float(np.max(np.abs(f["q_des"][:] - f["q"][:])))
        n = f["q"].shape[1]
    return result.status, err, n


def test_vendor_robot_runs_and_round_trips_through_its_run_file(tmp_path):
    """A continuous joint tracks beyond ±π; identify rebuilds the locked 2-joint robot from the run file
    (the spec's relative ``urdf:`` is not next to the run file: found as robots/NAME.urdf, same lock)."""
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "vendor.urdf").write_text(vendor_urdf())
    spec = tmp_path / "spec.yaml"
    traj = {"offset": [4.0, 0.3], "amplitude": 0.05, "omega": 6.0}
    spec.write_text(yaml.safe_dump(_spec({"urdf": "robots/vendor.urdf", "lock": LOCK}, traj)))
    status, err, n = _tracks(spec, tmp_path / "runs")
    assert status == "ok" and n == 2 and err < 1e-4
    [run_file] = (tmp_path / "runs").glob("*.h5")
    robot = resolve_data_robot([run_file], None)
    assert robot.joint_names == ["joint1", "joint2"] and robot.locked == LOCK


def test_validate_shows_what_was_read(urdf, tmp_path, cli):
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(_spec({"urdf": "vendor.urdf", "lock": LOCK}, {"amplitude": 0.05, "omega": 6.0})))
    result = cli("validate", spec)
    assert result.exit_code == 0, result.stderr
    text = " ".join(result.stderr.split())
    for words in (
        "joint1 (continuous)",
        "joint2 (revolute)",
        "locked: finger_joint1 = 0.02",
        "massless links on fixed joints merged: flange (into joint2)",
    ):
        assert words in text


def test_validate_bad_lock_exits_2_with_key_and_line(urdf, tmp_path, cli):
    spec = tmp_path / "spec.yaml"
    data = _spec({"urdf": "vendor.urdf", "lock": {"finger_joint9": 0.0}}, {"amplitude": 0.05, "omega": 6.0})
    spec.write_text(yaml.safe_dump(data, sort_keys=False))
    result = cli("validate", spec)
    assert result.exit_code == 2 and "Traceback" not in result.stderr
    assert "spec.yaml:" in result.stderr and "robot.lock.finger_joint9" in result.stderr


def test_xacro_missing_says_how_to_install(tmp_path, monkeypatch, cli):
    (tmp_path / "arm.urdf.xacro").write_text(vendor_urdf())
    monkeypatch.setitem(sys.modules, "xacro", None)  # import xacro raises ImportError
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(_spec({"urdf": "arm.urdf.xacro", "lock": LOCK}, {"amplitude": 0.05, "omega": 6.0})))
    result = cli("validate", spec)
    assert result.exit_code == 2 and "pip install xacro" in " ".join(result.stderr.split())


def test_xacro_is_expanded(tmp_path):
    pytest.importorskip("xacro", reason="the xacro package is not installed")
    text = vendor_urdf().replace(
        '<robot name="vendor">',
        '<robot name="vendor" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:property name="m2" value="2.5"/>',
    )
    text = text.replace(_link("link2", 2.0, 0.01, "0.2 0 0"), _link("link2", "${m2}", 0.01, "0.2 0 0"))
    (tmp_path / "arm.urdf.xacro").write_text(text)
    robot = load_robot({"urdf": str(tmp_path / "arm.urdf.xacro"), "lock": LOCK})
    assert robot.name == "arm" and robot.theta_urdf[robot.body_slice("link2")][0] == pytest.approx(2.6)


# -- Pinocchio's collection ----------------------------------------------------------

needs_collection = pytest.mark.skipif(
    collection_dir() is None, reason="example-robot-data is not installed (pip install 'robctl[robots]')"
)

ARMS = {  # name: (joints robctl sees, locked joints, continuous joints, a massless link merged)
    "panda": (7, {"panda_finger_joint1", "panda_finger_joint2"}, set(), "panda_link8"),
    "kinova": (6, set(), {"j2s6s200_joint_1", "j2s6s200_joint_4", "j2s6s200_joint_6"}, "j2s6s200_end_effector"),
    "xarm7": (7, set(), set(), None),
    "ur3": (6, set(), set(), "tool0"),
    "ur10": (6, set(), set(), "tool0"),
    "z1": (6, {"jointGripper"}, set(), None),
    "so101": (5, {"gripper"}, set(), None),
    "double_pendulum": (2, set(), set(), None),
}


def _offset(robot) -> list[float]:
    """Mid-range of each joint's position limits (0 where a limit is infinite)."""
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    return [float((a + b) / 2) if np.isfinite(a) and np.isfinite(b) and b - a < 1e3 else 0.0 for a, b in zip(lo, hi)]


@needs_collection
@pytest.mark.parametrize("name", sorted(ARMS))
def test_collection_arm_validates_and_tracks(name, tmp_path, cli):
    assert name in COLLECTION
    n, locked, continuous, massless = ARMS[name]
    ref = f"example-robot-data:{name}"
    robot = load_robot(ref)
    assert robot.n == n and set(robot.locked) == locked
    assert {j for j, t in robot.readout.joint_types.items() if t == "continuous"} == continuous
    assert robot.sidecar.uncertainty["payload"]["link"] == robot.bodies[-1].link_name
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(_spec(ref, {"offset": _offset(robot), "amplitude": 0.05, "omega": 6.0})))
    result = cli("validate", spec)
    assert result.exit_code == 0, result.stderr
    text = " ".join(result.stderr.split())
    assert f"robot {name} ({n} joint" in text and "joints: " in text
    assert all(j in text for j in robot.joint_names)
    if locked:
        assert "locked: " in text and all(j in text for j in locked)
    if massless:
        assert "massless links on fixed joints merged" in text and massless in text
    status, err, joints = _tracks(spec, tmp_path / "runs")
    assert status == "ok" and joints == n and err < 1e-3


@needs_collection
def test_collection_default_uncertainty_builds(tmp_path):
    spec = tmp_path / "spec.yaml"
    data = _spec("example-robot-data:panda", {"offset": [0, 0, 0, -1.5, 0, 1.8, 0], "amplitude": 0.05, "omega": 6})
    data["plant"] = "upper"
    spec.write_text(yaml.safe_dump(data))
    exp = build_experiment(load_spec(spec))
    assert exp.uncertainty.parameters.k > 0
    assert any("payload" in g for g in exp.uncertainty.parameters.names)


@needs_collection
def test_panda_fingers_can_be_unlocked_only_both_or_mimic_locked():
    with pytest.raises(SpecError, match="panda_finger_joint2.*mimics"):
        load_robot({"name": "example-robot-data:panda", "lock": {}})
    robot = load_robot({"name": "example-robot-data:panda", "lock": {"panda_finger_joint2": 0.0}})
    assert robot.n == 8 and robot.readout.joint_types["panda_finger_joint1"] == "prismatic"


def test_unknown_collection_robot_did_you_mean():
    with pytest.raises(SpecError, match="did you mean 'example-robot-data:panda'"):
        load_robot("example-robot-data:pandas")


def test_list_robots_lists_the_collection_or_how_to_install(cli):
    result = cli("list", "robots")
    assert result.exit_code == 0
    text = result.stdout
    if collection_dir() is None:
        assert "pip install" in text
    else:
        assert "example-robot-data:panda" in text and "example-robot-data:so101" in text


def test_identify_a_locked_robot_from_its_log(tmp_path, cli):
    """A vendor URDF with its fingers locked identifies from a 2-joint log (--robot as a YAML mapping)."""
    (tmp_path / "vendor.urdf").write_text(vendor_urdf())
    spec = tmp_path / "spec.yaml"
    data = _spec(
        {"urdf": "vendor.urdf", "lock": LOCK},
        {"offset": [0.0, 0.3], "amplitude": 0.5, "omega": [3.0, 4.0]},
        duration=1.2,
    )
    data["sensors"]["dt"] = 0.002
    spec.write_text(yaml.safe_dump(data))
    [result] = run_loaded(load_spec(spec), tmp_path / "runs")
    ref = f"{{urdf: {tmp_path / 'vendor.urdf'}, lock: {{finger_joint1: 0.02, finger_joint2: 0.02}}}}"
    out, prior = tmp_path / "set.yaml", tmp_path / "prior.yaml"
    prior.write_text("payload: {link: tcp, mass: [0.0, 1.0]}\n")  # a small structure: the fit stays quick
    identified = cli("identify", result.path, "--robot", ref, "--structure", prior, "--out", out)
    assert identified.exit_code == 0, identified.stderr
    fitted = yaml.safe_load(out.read_text())
    assert fitted["robot"] == "vendor" and all(not name.startswith("finger") for name in fitted["parameters"]["center"])
    unlocked = cli("identify", result.path, "--robot", str(tmp_path / "vendor.urdf"), "--out", tmp_path / "x.yaml")
    assert unlocked.exit_code == 2 and "mimics" in unlocked.stderr


def test_collection_not_installed_says_how(monkeypatch, cli):
    import robctl.robot_collection as collection

    monkeypatch.setattr(collection, "collection_dir", lambda: None)
    with pytest.raises(SpecError, match=r"not installed: pip install 'robctl\[robots\]'") as err:
        load_robot("example-robot-data:panda")
    assert err.value.path == "robot"
    listed = cli("list", "robots")
    assert listed.exit_code == 0 and "not installed" in listed.stdout and "robctl[robots]" in listed.stdout


PANDA_READY = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
"""Franka's ready pose, rad: inside every joint's limits."""


@needs_collection
@pytest.mark.slow  # long: a 7-joint closed loop and a fit (over a second)
def test_a_users_panda_urdf_with_its_fingers_locked_identifies_from_a_7_joint_log(tmp_path, cli):
    """The panda URDF as a user has it (a copy, outside the collection), fingers locked, fitted to a 7-joint log.

    The log is a computed-torque run of the same arm with torque noise; the identified set contains every
    measured torque and has no finger parameters.
    """
    source = collection_dir() / COLLECTION["panda"].urdf
    urdf = tmp_path / "my_panda.urdf"
    shutil.copy(source, urdf)  # mesh paths inside it point nowhere from here: never read
    lock = {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    spec = tmp_path / "spec.yaml"
    data = _spec(
        {"urdf": str(urdf), "lock": lock},
        {"offset": PANDA_READY, "amplitude": 0.3, "omega": [1.0, 1.3, 1.6, 1.9, 2.2, 2.5, 2.8]},
        duration=1.0,
    )
    data["sensors"].update(dt=0.002, torque_noise=0.05)
    spec.write_text(yaml.safe_dump(data))
    [result] = run_loaded(load_spec(spec), tmp_path / "runs")
    assert result.status == "ok"
    ref = yaml.safe_dump({"urdf": str(urdf), "lock": lock}, default_flow_style=True).strip()
    prior = tmp_path / "prior.yaml"
    prior.write_text("payload: {link: panda_link7, mass: [0.0, 2.0]}\ndisturbance: {bound: 5.0}\n")
    out = tmp_path / "set.yaml"
    identified = cli("identify", result.path, "--robot", ref, "--structure", prior, "--out", out, "--json")
    assert identified.exit_code == 0, identified.stderr
    report = json.loads(identified.stdout)
    assert report["training"]["contained_fraction"] == 1.0, report["training"]
    fitted = yaml.safe_load(out.read_text())
    names = fitted["parameters"]["center"]
    assert len(names) == 7 * 10 + 7 * 3  # 7 bodies' dynamic parameters, then armature, viscous, Coulomb per joint
    assert {name.split(".")[0] for name in list(names)[:70]} == {f"panda_link{i}" for i in range(1, 8)}
    assert not any("finger" in name for name in names)
