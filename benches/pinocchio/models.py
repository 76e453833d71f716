#!/usr/bin/env python3
"""Builds Pinocchio's models of the arms rmc's dynamics benchmarks use, checks that they are the
same arms as rmc's built-in models, and writes them for the C++ timing program.

    models.py RMC_MODELS_JSON OUT_DIR

RMC_MODELS_JSON is what `cargo run --release -p rmc-benches --example bench_models` prints: per
model, the benchmark state and rmc's M, C, G, RNEA torque and ABA q̈ there. The Pinocchio models:

- ``panda``: ``dynamics/tests/fixtures/panda.urdf`` (example-robot-data) with the two finger
  joints locked at 0 (``buildReducedModel``, as rmc's importer does), armature 0.1 kg·m² on
  every joint, as rmc's built-in (the Menagerie's drives);
- ``ur5``: ``dynamics/tests/fixtures/ur5_robot.urdf``, rmc's armature (none);
- ``slotine-li-2link``: no URDF exists; one is written here from rmc's own model file
  (``dynamics/models/slotine-li-2link.toml``: joint origins, axes and inertials, the same
  quantities a URDF carries).

Each is checked against rmc's values at the benchmark state (relative 1e-9); a mismatch is an
error, not a table. Then every joint is written out (type, parent, placement, inertia,
armature) with Pinocchio's own values at the state, for ``bench.cpp``, which rebuilds the model
with ``Model::addJoint`` in its own translation unit (compiled ``-O3 -march=native``: the
algorithms inlined, no library built for another CPU) and checks them again before timing.
"""
import json
import math
import os
import sys
import tomllib

import numpy as np
import pinocchio as pin

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
FIXTURES = os.path.join(REPO, "dynamics", "tests", "fixtures")


def rpy_of(r):
    """URDF roll-pitch-yaw (R = Rz(y) Ry(p) Rx(r)) of a rotation matrix."""
    pitch = math.asin(max(-1.0, min(1.0, -r[2][0])))
    if abs(math.cos(pitch)) > 1e-12:
        roll = math.atan2(r[2][1], r[2][2])
        yaw = math.atan2(r[1][0], r[0][0])
    else:
        roll = math.atan2(-r[1][2], r[1][1])
        yaw = 0.0
    return roll, pitch, yaw


def urdf_from_rmc_toml(path, out):
    """A URDF of an rmc TOML model (revolute and prismatic joints; inertia about the centre of
    mass in the link frame, as URDF has it)."""
    with open(path, "rb") as f:
        m = tomllib.load(f)
    lines = [f'<robot name="{m["name"]}">', f'  <link name="{m.get("base", "base")}"/>']
    parent = m.get("base", "base")
    for j in m["joint"]:
        if j["type"] not in ("revolute", "prismatic"):
            raise SystemExit(f"{path}: joint {j['name']}: only revolute and prismatic joints are converted")
        xyz = j.get("xyz", [0.0, 0.0, 0.0])
        if "rotation" in j:
            rpy = rpy_of(j["rotation"])
        else:
            rpy = j.get("rpy", [0.0, 0.0, 0.0])
        axis = j.get("axis", [0.0, 0.0, 1.0])
        lines.append(f'  <joint name="{j["name"]}" type="{j["type"]}">')
        lines.append(f'    <parent link="{parent}"/><child link="{j["link"]}"/>')
        lines.append(f'    <origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}" rpy="{rpy[0]!r} {rpy[1]!r} {rpy[2]!r}"/>')
        lines.append(f'    <axis xyz="{axis[0]!r} {axis[1]!r} {axis[2]!r}"/>')
        lines.append('    <limit lower="-10" upper="10" effort="1000" velocity="100"/>')
        lines.append("  </joint>")
        lines.append(f'  <link name="{j["link"]}">')
        if "inertial" in j:
            i = j["inertial"]
            c = i.get("com", [0.0, 0.0, 0.0])
            t = i["inertia"]
            lines.append("    <inertial>")
            lines.append(f'      <origin xyz="{c[0]!r} {c[1]!r} {c[2]!r}"/>')
            lines.append(f'      <mass value="{i["mass"]!r}"/>')
            lines.append(
                f'      <inertia ixx="{t["ixx"]!r}" ixy="{t.get("ixy", 0.0)!r}" ixz="{t.get("ixz", 0.0)!r}" '
                f'iyy="{t["iyy"]!r}" iyz="{t.get("iyz", 0.0)!r}" izz="{t["izz"]!r}"/>'
            )
            lines.append("    </inertial>")
        lines.append("  </link>")
        parent = j["link"]
    lines.append("</robot>")
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")
    return out


def load(name, out_dir):
    if name == "panda":
        model = pin.buildModelFromUrdf(os.path.join(FIXTURES, "panda.urdf"))
        lock = [model.getJointId(j) for j in ("panda_finger_joint1", "panda_finger_joint2")]
        model = pin.buildReducedModel(model, lock, pin.neutral(model))
        return model, "dynamics/tests/fixtures/panda.urdf (fingers locked at 0)"
    if name == "ur5":
        return pin.buildModelFromUrdf(os.path.join(FIXTURES, "ur5_robot.urdf")), "dynamics/tests/fixtures/ur5_robot.urdf"
    toml = os.path.join(REPO, "dynamics", "models", f"{name}.toml")
    urdf = urdf_from_rmc_toml(toml, os.path.join(out_dir, f"{name}.urdf"))
    return pin.buildModelFromUrdf(urdf), f"{os.path.basename(urdf)}, written from dynamics/models/{name}.toml"


def values(model, q, qd, qdd):
    data = model.createData()
    m = pin.crba(model, data, q).copy()
    m = np.triu(m) + np.triu(m, 1).T
    return {
        "M": m,
        "C": pin.computeCoriolisMatrix(model, data, q, qd).copy(),
        "G": pin.computeGeneralizedGravity(model, data, q).copy(),
        "rnea": pin.rnea(model, data, q, qd, qdd).copy(),
        "aba": pin.aba(model, data, q, qd, qdd).copy(),
    }


def joint_line(model, i):
    jm = model.joints[i]
    kind = jm.shortname()
    short = {
        "JointModelRX": "RX",
        "JointModelRY": "RY",
        "JointModelRZ": "RZ",
        "JointModelPX": "PX",
        "JointModelPY": "PY",
        "JointModelPZ": "PZ",
        "JointModelRevoluteUnaligned": "RU",
        "JointModelPrismaticUnaligned": "PU",
    }.get(kind)
    if short is None:
        raise SystemExit(f"joint {model.names[i]}: {kind} is not handled by bench.cpp")
    axis = [0.0, 0.0, 0.0]
    if short in ("RU", "PU"):
        axis = list(jm.extract().axis)
    return f"joint {short} {model.parents[i]} {axis[0]!r} {axis[1]!r} {axis[2]!r} {model.names[i]}"


def write_model(path, model, st, pv):
    with open(path, "w") as f:
        g = model.gravity.linear
        f.write(f"nv {model.nv}\ngravity {float(g[0])!r} {float(g[1])!r} {float(g[2])!r}\n")
        for i in range(1, model.njoints):
            f.write(joint_line(model, i) + "\n")
            p = model.jointPlacements[i]
            r, t = p.rotation, p.translation
            f.write("placement " + " ".join(repr(float(x)) for x in list(r.flatten()) + list(t)) + "\n")
            y = model.inertias[i]
            c, ii = y.lever, y.inertia
            f.write(
                "inertia "
                + " ".join(repr(float(x)) for x in [y.mass, c[0], c[1], c[2], ii[0, 0], ii[0, 1], ii[0, 2], ii[1, 1], ii[1, 2], ii[2, 2]])
                + f"\narmature {float(model.armature[i - 1])!r}\n"
            )
        for k in ("q", "qd", "qdd"):
            f.write(k + " " + " ".join(repr(float(x)) for x in st[k]) + "\n")
        for k in ("rnea", "G", "aba"):
            f.write("expect_" + k + " " + " ".join(repr(float(x)) for x in pv[k]) + "\n")
        f.write("expect_M " + " ".join(repr(float(x)) for x in pv["M"].flatten()) + "\n")
        f.write("expect_C " + " ".join(repr(float(x)) for x in pv["C"].flatten()) + "\n")


def main():
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    with open(sys.argv[1]) as f:
        rmc = json.load(f)
    out_dir = sys.argv[2]
    os.makedirs(out_dir, exist_ok=True)
    report = []
    for rm in rmc["models"]:
        name = rm["name"]
        model, source = load(name, out_dir)
        if model.nv != rm["dof"] or model.nq != rm["dof"]:
            raise SystemExit(f"{name}: Pinocchio's model has nq {model.nq}, nv {model.nv}; rmc's {rm['dof']} joints")
        names = [model.names[i] for i in range(1, model.njoints)]
        if names != rm["joints"]:
            raise SystemExit(f"{name}: joints {names} against rmc's {rm['joints']}")
        model.armature = np.array(rm["armature"], dtype=float)
        model.gravity.linear = np.array(rm["gravity"], dtype=float)
        st = {k: np.array(rm[k], dtype=float) for k in ("q", "qd", "qdd")}
        pv = values(model, st["q"], st["qd"], st["qdd"])
        worst = {}
        for k in ("M", "C", "G", "rnea", "aba"):
            a, b = np.array(rm[k], dtype=float), pv[k]
            scale = max(1.0, float(np.max(np.abs(b))))
            worst[k] = float(np.max(np.abs(a - b))) / scale
            if worst[k] > 1e-9:
                raise SystemExit(
                    f"{name}: rmc's {k} differs from Pinocchio's by {worst[k]:.3e} (relative) at the benchmark state: "
                    f"not the same model ({source})\nrmc:\n{a}\npinocchio:\n{b}"
                )
        write_model(os.path.join(out_dir, f"{name}.model"), model, st, pv)
        report.append({"name": name, "source": source, "dof": model.nv, "max_relative_difference": worst})
        print(
            f"models.py: {name}: {source}, {model.nv} joints; rmc and Pinocchio agree at the benchmark state "
            f"(largest relative difference {max(worst.values()):.1e} over M, C, G, RNEA, ABA)",
            file=sys.stderr,
        )
    with open(os.path.join(out_dir, "models.json"), "w") as f:
        json.dump({"pinocchio": pin.__version__, "models": report}, f, indent=1)


if __name__ == "__main__":
    main()
