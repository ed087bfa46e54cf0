"""The Foxglove 3D scene of a simulation log, decoded with decoders we did
not write: the ``mcap`` reader with ``mcap-protobuf-support`` (the schema
descriptor embedded in the log) and the official compiled types of
``foxglove-schemas-protobuf``.

A 8 s piece of the README slew of examples/dasfa2 (the slew starts at 5 s,
the array_py drive turns, the modules ring). The references are computed
here from the open-format modal files with numpy and from model.toml: the
N -> B transform is the logged attitude and position, each B -> A_i
transform is ``exp((Psi_i eta_b)~) R_BA0 Rot(h_i, theta_i)`` with the
logged hinge angle, translated to ``r_i + U_i eta_b`` (docs/theory.md
section 3), and the scene's node positions are ``rho + Phi eta`` with the
logged modal coordinates.
"""

from __future__ import annotations

import json
import sys
import types

import numpy as np
import pytest
from conftest import REPO

import dasfa

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    tomllib = pytest.importorskip("tomli")


@pytest.fixture(scope="module")
def deps():
    """The decoders we did not write, imported inside a test so that a missing
    package fails under ``DASFA_REQUIRE_PY=1`` (conftest.py) instead of
    skipping the module at collection."""
    return types.SimpleNamespace(
        reader=pytest.importorskip("mcap.reader"),
        decoder=pytest.importorskip("mcap.decoder"),
        protobuf=pytest.importorskip("mcap_protobuf.decoder"),
        tf=pytest.importorskip("foxglove_schemas_protobuf.FrameTransforms_pb2"),
        scene=pytest.importorskip("foxglove_schemas_protobuf.SceneUpdate_pb2"),
        Rotation=pytest.importorskip("scipy.spatial.transform").Rotation,
    )


EXAMPLE = REPO / "examples" / "dasfa2"


def open_format(path):
    """Node ids, positions (N, 3), mode ids and shapes (n, N, 6) of an open-format file."""
    d = json.loads(path.read_text())
    assert d["units"] == {"length": "m", "mass": "kg"}
    return (
        np.array(d["nodes"]["ids"]),
        np.array(d["nodes"]["positions"], float),
        np.array(d["modes"]["ids"]),
        np.array(d["modes"]["shapes"], float),
        [tuple(e) for e in d.get("edges", [])],
    )


@pytest.fixture(scope="module")
def slew_log(tmp_path_factory, deps):
    text = (EXAMPLE / "slew.toml").read_text()
    assert "duration = 120.0" in text
    scen = tmp_path_factory.mktemp("fox") / "slew8.toml"
    scen.write_text(text.replace("duration = 120.0", "duration = 8.0"))
    log = scen.with_suffix(".mcap")
    model = dasfa.build(EXAMPLE / "model.toml")
    model.simulate(scen, log=log)
    summary, topics = read(deps, log)
    return model, topics


def read(deps, log):
    """The summary and, per topic, [(log_time, schema, channel, message,
    decoded)]: the protobuf topics decoded by mcap-protobuf-support from the
    schema stored in the log, the JSON topics by json.loads."""

    class Json(deps.decoder.DecoderFactory):
        def decoder_for(self, message_encoding, schema):
            return json.loads if message_encoding == "json" else None

    out: dict[str, list] = {}
    with open(log, "rb") as f:
        r = deps.reader.make_reader(f, decoder_factories=[deps.protobuf.DecoderFactory(), Json()])
        summary = r.get_summary()
        for schema, channel, message, decoded in r.iter_decoded_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append((message.log_time, schema, channel, message, decoded))
    return summary, out


def test_the_scene_topics_use_the_foxglove_schemas(slew_log, deps):
    _, topics = slew_log
    n = len(topics["/attitude"])
    assert n == 81  # 8 s every 0.1 s
    for topic, name, official in [
        ("/tf", "foxglove.FrameTransforms", deps.tf.FrameTransforms),
        ("/scene", "foxglove.SceneUpdate", deps.scene.SceneUpdate),
    ]:
        msgs = topics[topic]
        # one message per log sample, at the log times
        assert [m[0] for m in msgs] == [m[0] for m in topics["/attitude"]], topic
        _, schema, channel, message, decoded = msgs[0]
        assert schema.name == name and schema.encoding == "protobuf" and channel.message_encoding == "protobuf"
        # the embedded descriptor decodes to the same message as the official compiled type
        ref = official.FromString(message.data)
        assert decoded.SerializeToString(deterministic=True) == ref.SerializeToString(deterministic=True)
        assert ref.DESCRIPTOR.full_name == name
    # the PD controller's target is on /target
    tgt = topics["/target"]
    assert len(tgt) == n
    assert [m[4]["t"] for m in tgt] == [m[4]["t"] for m in topics["/attitude"]]


def test_transforms_compose_to_the_logged_attitude_and_hinge_angles(slew_log, deps):
    model, topics = slew_log
    Rotation = deps.Rotation
    spec = tomllib.loads((EXAMPLE / "model.toml").read_text())
    built = model.to_dict()
    kept = {c["name"]: c["mode_ids"] for c in built["components"]}
    O = np.array(built["reference_point"])
    body_ids, body_pos, body_mode_ids, body_shapes, _ = open_format(EXAMPLE / spec["body"]["modal"])
    cols_b = [list(body_mode_ids).index(k) for k in kept["truss_module"]]
    by_time = lambda topic: {m[0]: m[4] for m in topics[topic]}  # noqa: E731
    att, rates, hinges, modes = by_time("/attitude"), by_time("/rates"), by_time("/hinges"), by_time("/modes")
    turned = 0.0
    for t, _, _, _, tf in topics["/tf"]:
        frames = {x.child_frame_id: x for x in tf.transforms}
        nb = frames["B"]
        assert nb.parent_frame_id == "N"
        q = att[t]["quaternion"]  # w, x, y, z
        got = [nb.rotation.w, nb.rotation.x, nb.rotation.y, nb.rotation.z]
        np.testing.assert_allclose(got, q, rtol=0, atol=1e-12)
        p = rates[t]["position"]
        np.testing.assert_allclose([nb.translation.x, nb.translation.y, nb.translation.z], p, rtol=0, atol=1e-12)
        # the module's frame: B axes at the model origin
        m = frames["truss_module"]
        assert m.parent_frame_id == "B"
        np.testing.assert_allclose([m.translation.x, m.translation.y, m.translation.z], -O, rtol=0, atol=1e-15)
        eta_b = np.array(modes[t]["truss_module"]["eta"])
        for a in spec["appendage"]:
            name = a["name"]
            x = frames[name]
            assert x.parent_frame_id == "B"
            R = Rotation.from_quat([x.rotation.x, x.rotation.y, x.rotation.z, x.rotation.w]).as_matrix()
            if "body_grid" in a["attach"]:
                j = list(body_ids).index(a["attach"]["body_grid"])
                U = body_shapes[cols_b, j, :3].T
                Psi = body_shapes[cols_b, j, 3:].T if spec["model"].get("hinge_rotation", True) else np.zeros((3, len(cols_b)))
                r = body_pos[j] - O
            else:
                U = Psi = np.zeros((3, len(cols_b)))
                r = np.array(a["attach"]["core"], float) - O
            np.testing.assert_allclose([x.translation.x, x.translation.y, x.translation.z], r + U @ eta_b, rtol=0, atol=1e-12)
            o = a["orientation"]
            R_BA0 = Rotation.from_euler(o["sequence"], o["euler_deg"], degrees=True).as_matrix()
            hinge = a.get("hinge", {"axis": [0.0, 0.0, 1.0]})
            h = np.array(hinge["axis"], float) / np.linalg.norm(hinge["axis"])
            # remove the module's elastic rotation and R_BA0: a rotation about h by the hinge angle
            rot_h = R_BA0.T @ Rotation.from_rotvec(Psi @ eta_b).as_matrix().T @ R
            rv = Rotation.from_matrix(rot_h).as_rotvec()
            theta = np.radians(hinges[t][name]["angle_deg"])
            np.testing.assert_allclose(rv, theta * h, rtol=0, atol=1e-12, err_msg=f"{name} at {t}")
            if name == "array_py":
                turned = max(turned, abs(theta - np.radians(30.0)))
            assert np.linalg.norm(Psi @ eta_b) < 1e-2
    # the drive turned array_py (0.06 deg/s for 8 s) and the B frame has begun
    # to follow the slew (the target is at 0.025 deg at 8 s, B at 0.0056 deg)
    assert turned > np.radians(0.4)
    assert abs(att[max(att)]["rotation_vector_deg"][2]) > 2e-3


def test_scene_nodes_are_the_undeformed_positions_plus_the_logged_deformation(slew_log):
    model, topics = slew_log
    spec = tomllib.loads((EXAMPLE / "model.toml").read_text())
    kept = {c["name"]: c["mode_ids"] for c in model.to_dict()["components"]}
    comps = {"truss_module": (EXAMPLE / spec["body"]["modal"], None)}
    for a in spec["appendage"]:
        comps[a["name"]] = (EXAMPLE / a["modal"], a["clamp_grid"])
    files = {}
    for name, (path, clamp) in comps.items():
        ids, pos, mode_ids, shapes, edges = open_format(path)
        if clamp is not None:
            pos = pos - pos[list(ids).index(clamp)]
        cols = [list(mode_ids).index(k) for k in kept[name]]
        index = {g: j for j, g in enumerate(ids)}
        files[name] = (pos, shapes[cols, :, :3], [index[a] for e in edges for a in e])
    modes = {m[0]: m[4] for m in topics["/modes"]}
    # the rigid core: the box of its mass and principal moments
    # (I_xx = m (b^2 + c^2) / 12, ...) at its centre of mass, in B (from O)
    m_c, J_c = spec["core"]["mass"], np.diag(np.array(spec["core"]["inertia"], float))
    sides = np.sqrt(6.0 * (J_c.sum() - 2.0 * J_c) / m_c)
    centre = np.array(spec["core"]["center_of_mass"], float) - np.array(model.to_dict()["reference_point"])
    moved = 0.0
    for t, _, _, _, scene in topics["/scene"]:
        entities = {e.id: e for e in scene.entities}
        assert set(entities) == {"core", *comps}
        core = entities["core"]
        assert core.frame_id == "B" and core.frame_locked
        (cube,) = core.cubes
        np.testing.assert_allclose([cube.size.x, cube.size.y, cube.size.z], sides, rtol=1e-12)
        p = cube.pose.position
        np.testing.assert_allclose([p.x, p.y, p.z], centre, rtol=0, atol=1e-12)
        (edges,) = core.lines
        corners = np.array([[q.x, q.y, q.z] for q in edges.points])
        np.testing.assert_allclose(np.abs(corners - centre), np.tile(sides / 2, (8, 1)), rtol=1e-12)
        assert len(edges.indices) == 24  # the 12 edges of the box
        for name, (pos, phi, indices) in files.items():
            e = entities[name]
            assert e.frame_id == name and e.frame_locked
            (line,) = e.lines
            assert line.type == line.LINE_LIST
            assert list(line.indices) == indices
            eta = np.array(modes[t][name]["eta"])
            want = pos + np.einsum("k,knd->nd", eta, phi)
            got = np.array([[p.x, p.y, p.z] for p in line.points])
            scale = np.abs(pos).max()
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * scale, err_msg=f"{name} at {t}")
            moved = max(moved, np.abs(got - pos).max())
    # the slew rings the structure: the deformation is not round-off
    assert moved > 1e-6
