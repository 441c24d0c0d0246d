"""Result files (.npz) that are truncated, corrupted, forged or too large are refused with one
error type, :class:`ResultFileError` (a ModelError: exit 2 in the CLI), naming the file and
what is wrong — before any array is allocated (issue 15 item 6). Results record the model's
hash and the package version."""
from __future__ import annotations

import io
import json
import struct
import tracemalloc
import zipfile

import numpy as np
import pytest

from windmill_fe import load_model
from windmill_fe.errors import ModelError, ResultFileError
from windmill_fe.model import model_hash
from windmill_fe.results import Campbell, Modes, load_result


def _modes():
    lam = np.array([-0.1 + 10j, -0.2 + 20j])
    return Modes(speed=1.0, eigenvalues=lam, shapes=np.eye(3, 2) * (1 + 0.5j),
                 dofs=[(1, "uy"), (1, "uz"), (2, "uy")], whirl=["forward", "backward"],
                 whirl_index=np.array([1.0, -1.0]), node_x=np.array([0.0, 0.0, 1.0]))


def _members(path):
    with zipfile.ZipFile(path) as z:
        return {i.filename: z.read(i) for i in z.infolist()}


def _write_zip(path, members, compression=zipfile.ZIP_STORED):
    with zipfile.ZipFile(path, "w", compression=compression) as z:
        for name, data in members.items():
            z.writestr(name, data)
    return path


def _npy(arr) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.asarray(arr), allow_pickle=False)
    return buf.getvalue()


def _meta(path) -> dict:
    raw = _members(path)["__meta__.npy"]
    return json.loads(np.load(io.BytesIO(raw)).tobytes().decode())


def _with_meta(members, doc):
    out = dict(members)
    out["__meta__.npy"] = _npy(np.frombuffer(json.dumps(doc).encode(), np.uint8))
    return out


def _refused(path, match):
    with pytest.raises(ResultFileError, match=match) as info:
        load_result(path)
    assert str(path) in str(info.value)  # the message names the file
    assert isinstance(info.value, ModelError)  # -> exit 2 in the CLI
    return info.value


def test_truncated_files_at_every_length_are_refused(tmp_path):
    good = _modes().save(tmp_path / "m.npz")
    data = good.read_bytes()
    # every prefix shorter than the file (a kill during a non-atomic write): 60 cut points
    # spread over the whole file plus the first and last few bytes
    cuts = sorted(set(np.linspace(0, len(data) - 1, 60).astype(int)) | {1, 2, len(data) - 1})
    for n in cuts:
        p = tmp_path / f"cut{n}.npz"
        p.write_bytes(data[:n])
        with pytest.raises(ResultFileError):
            load_result(p)
    assert load_result(good) == _modes()


def test_flipped_bytes_never_escape_as_another_exception(tmp_path):
    good = _modes().save(tmp_path / "m.npz")
    data = bytearray(good.read_bytes())
    rng = np.random.default_rng(15)
    for k, pos in enumerate(rng.integers(0, len(data), 80)):
        bad = bytearray(data)
        bad[pos] ^= 0xFF
        p = tmp_path / f"flip{k}.npz"
        p.write_bytes(bytes(bad))
        try:
            r = load_result(p)
        except ResultFileError:
            continue
        # a flip inside a stored array's data is not detectable without the CRC in numpy's
        # reader -- zipfile checks the CRC, so a loaded result is the original
        assert r == _modes()


def test_forged_header_asking_for_93_gib_refused_without_allocating(tmp_path):
    # a ~250-byte archive whose only array header claims shape (12_500_000_000,) float64
    header = b"{'descr': '<f8', 'fortran_order': False, 'shape': (12500000000,), }"
    header += b" " * (63 - len(header) % 64) + b"\n"
    npy = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header + b"\0" * 16
    good = _members(_modes().save(tmp_path / "m.npz"))
    p = _write_zip(tmp_path / "forged.npz", {"__meta__.npy": good["__meta__.npy"],
                                            "a_eigenvalues.npy": npy})
    assert p.stat().st_size < 1000
    tracemalloc.start()
    _refused(p, "declares .*100000000000 bytes.*archive holds 16 bytes")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 50e6  # refused from the header: nothing near 93 GiB (or 1 GB) allocated


def test_zip_bomb_refused_before_decompressing(tmp_path):
    # 64 MiB of zeros deflate to ~64 kB (ratio ~1000): refused from the zip directory, the
    # member is never inflated
    zeros = np.zeros(8 * 2**20)
    good = _members(_modes().save(tmp_path / "m.npz"))
    p = _write_zip(tmp_path / "bomb.npz", {"__meta__.npy": good["__meta__.npy"],
                                          "a_eigenvalues.npy": _npy(zeros)},
                   compression=zipfile.ZIP_DEFLATED)
    assert p.stat().st_size < 2e6
    _refused(p, "zip bomb")


def test_stated_size_limit(tmp_path, monkeypatch):
    p = _modes().save(tmp_path / "m.npz")
    monkeypatch.setenv("WINDMILL_MAX_RESULT_BYTES", "1000")
    _refused(p, "more than the limit of 1000 bytes")
    monkeypatch.delenv("WINDMILL_MAX_RESULT_BYTES")
    assert load_result(p) == _modes()


@pytest.mark.parametrize("case", [
    "not_json", "json_list", "no_type", "fields_not_mapping", "version_text", "unknown_type",
    "missing_field", "text_eigenvalues", "bad_dofs", "object_member", "foreign_member",
    "undeclared_array", "declared_shape_differs", "meta_not_bytes", "plain_text",
    "empty_zip", "directory"])
def test_forged_result_files(tmp_path, case):
    src = _modes().save(tmp_path / "m.npz")
    members, doc = _members(src), _meta(src)
    p = tmp_path / f"{case}.npz"
    match = {
        "not_json": "not UTF-8 JSON", "json_list": "not a JSON object",
        "no_type": "no result type", "fields_not_mapping": "no fields mapping",
        "version_text": "format_version must be an integer", "unknown_type": "unknown result",
        "missing_field": "lacks the field eigenvalues", "text_eigenvalues":
        "'eigenvalues': expected numbers", "bad_dofs": "field 'dofs' is malformed",
        "object_member": "corrupted result file|Python objects", "foreign_member":
        "unexpected archive member", "undeclared_array": "differ from those the metadata",
        "declared_shape_differs": "the metadata declare", "meta_not_bytes":
        "__meta__ must be UTF-8 bytes", "plain_text": "not a valid .npz",
        "empty_zip": "no __meta__", "directory": "is a directory"}[case]
    if case == "not_json":
        members["__meta__.npy"] = _npy(np.frombuffer(b"\xff{not json", np.uint8))
    elif case == "json_list":
        members = _with_meta(members, [1, 2])
    elif case == "no_type":
        members = _with_meta(members, {k: v for k, v in doc.items() if k != "type"})
    elif case == "fields_not_mapping":
        members = _with_meta(members, {**doc, "fields": [1]})
    elif case == "version_text":
        members = _with_meta(members, {**doc, "format_version": "1"})
    elif case == "unknown_type":
        members = _with_meta(members, {**doc, "type": "Bogus"})
    elif case == "missing_field":
        del members["a_eigenvalues.npy"]
        doc["arrays"].pop("a_eigenvalues")
        members = _with_meta(members, doc)
    elif case == "text_eigenvalues":  # was a UFuncNoLoopError in frequency_hz
        members["a_eigenvalues.npy"] = _npy(np.array(["a", "b"]))
        doc["arrays"]["a_eigenvalues"] = ["<U1", [2]]
        members = _with_meta(members, doc)
    elif case == "bad_dofs":
        members = _with_meta(members, {**doc, "fields": {**doc["fields"], "dofs": [[1], 2]}})
    elif case == "object_member":
        hdr = b"{'descr': '|O', 'fortran_order': False, 'shape': (1,), }"
        hdr += b" " * (63 - len(hdr) % 64) + b"\n"
        members["a_shapes.npy"] = (b"\x93NUMPY\x01\x00" + struct.pack("<H", len(hdr)) + hdr
                                   + b"\x80\x04N.")
    elif case == "foreign_member":
        members["evil.py"] = b"print('x')"
    elif case == "undeclared_array":
        members["a_extra.npy"] = _npy(np.zeros(2))
    elif case == "declared_shape_differs":
        doc["arrays"]["a_eigenvalues"][1] = [3]
        members = _with_meta(members, doc)
    elif case == "meta_not_bytes":
        members["__meta__.npy"] = _npy(np.zeros(3))
    if case == "plain_text":
        p.write_text("hello")
    elif case == "empty_zip":
        _write_zip(p, {})
    elif case == "directory":
        p.mkdir()
    else:
        _write_zip(p, members)
    _refused(p, match)


def test_missing_file(tmp_path):
    _refused(tmp_path / "nope.npz", "not found")


def test_result_records_model_hash_and_version(tmp_path):
    model = load_model("jeffcott_4dof")
    m = _modes()
    assert m.model_hash is None
    p = m.save(tmp_path / "m.npz", model=model)
    back = load_result(p)
    assert back.model_hash == model_hash(model) == m.model_hash
    from windmill_fe import __version__
    assert back.package_version == __version__
    assert back == m  # the hash is provenance, not a field compared by ==
    # a file without a recorded hash loads with None
    assert load_result(_modes().save(tmp_path / "n.npz")).model_hash is None


def test_model_hash_is_stable_and_content_sensitive():
    a, b = load_model("jeffcott_4dof"), load_model("jeffcott_4dof")
    assert model_hash(a) == model_hash(b) and len(model_hash(a)) == 64
    assert model_hash(load_model("jeffcott_4dof", overrides=["reference_speed=2"])) \
        != model_hash(a)
    c = load_model("rig_setup_A")
    # one element parameter changed by 1 ulp changes the hash
    el = next(e for e in c.elements if "outer_diameter" in e.params)
    before = model_hash(c)
    el.params["outer_diameter"] = np.nextafter(el.params["outer_diameter"], 1.0)
    assert model_hash(c) != before
    assert model_hash(a) != before


def test_campbell_text_whirl_round_trips(tmp_path):
    c = Campbell(speeds=np.array([0.0, 1.0]), eigenvalues=np.ones((2, 1), complex) * 1j,
                 whirl=np.array([["forward"], ["backward"]]), mac=np.ones((2, 1)))
    assert load_result(c.save(tmp_path / "c.npz")) == c
