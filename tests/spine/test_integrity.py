"""Integrity and path safety of the dataset contract: checksums, missing chunks, names, domains."""

import json
import shutil

import numpy as np
import pandas as pd
import pytest

from hsuav import groundtruth as gtmod
from hsuav.dataset import (
    ArraySpec,
    Dataset,
    DatasetError,
    SequenceReader,
    SequenceWriter,
    dataset_identity,
    frame_checksum,
    same_dataset,
    validate_dataset,
)
from hsuav.paths import PathSafetyError, check_name, check_output_folder, child, is_safe_name
from hsuav.testing.damage import damage_file


def test_writer_records_a_checksum_per_frame_and_array(synthetic_dataset):
    seq = SequenceReader(synthetic_dataset / "sequences" / "seq_0001")
    sums = seq.checksums
    assert set(sums) == {"cube", "pan", "clean"} and all(len(v) == 4 for v in sums.values())
    assert sums["cube"][2] == frame_checksum(seq.read("cube", 2))
    assert seq.check_integrity() == 3 * 4
    assert validate_dataset(synthetic_dataset, deep=True).valid


def test_a_missing_chunk_is_an_error_not_zeros(synthetic_dataset):
    seq_dir = synthetic_dataset / "sequences" / "seq_0001"
    chunk = seq_dir / "data.zarr" / "cube" / "c" / "2" / "0" / "0" / "0"
    assert chunk.is_file()
    chunk.unlink()
    seq = SequenceReader(seq_dir)  # opening is cheap: no chunk is read
    seq.cube_dn(1)
    with pytest.raises(DatasetError, match=r"data.zarr/cube: frame 2 is missing"):
        seq.cube_dn(2)
    with pytest.raises(DatasetError, match=r"3 of 4 frame chunks present"):
        seq.check_integrity()
    report = validate_dataset(synthetic_dataset, deep=True)
    assert list(report.problems) == ["seq_0001"] and report.ok == {"seq_0002": 9}
    with pytest.raises(DatasetError, match="seq_0001"):
        report.raise_if_invalid()


@pytest.mark.parametrize("damage", ["truncate", "random", "empty", "swap"])
def test_deep_check_finds_damaged_chunks(synthetic_dataset, damage):
    seq_dir = synthetic_dataset / "sequences" / "seq_0002"
    chunk = seq_dir / "data.zarr" / "pan" / "c" / "1" / "0" / "0"
    damage_file(chunk, damage, other=seq_dir / "data.zarr" / "pan" / "c" / "2" / "0" / "0", parts=2)
    with pytest.raises(DatasetError, match=r"seq_0002/data.zarr/pan: frame 1"):
        SequenceReader(seq_dir).check_integrity()
    assert validate_dataset(synthetic_dataset).valid  # the shallow check opens, reads no frame
    assert not validate_dataset(synthetic_dataset, deep=True).valid


def test_verified_reads_hash_a_chunk_once_until_its_file_changes(synthetic_dataset, monkeypatch):
    """What a bench of several trackers does: each task reads the sequence verified; a process
    hashes each chunk file once, and again only after the file was written or replaced."""
    import hsuav.dataset as D

    hashed = []
    monkeypatch.setattr(D, "frame_checksum", lambda data: hashed.append(1) or frame_checksum(data))
    D.forget_verified_chunks()
    seq_dir = synthetic_dataset / "sequences" / "seq_0002"
    for _ in range(3):  # three tasks on the sequence
        seq = SequenceReader(seq_dir, verify=True)
        for t in range(seq.n_frames):
            seq.frame(t)
    assert len(hashed) == 2 * seq.n_frames  # cube and pan, hashed by the first task only
    pan = seq_dir / "data.zarr" / "pan" / "c"
    original = (pan / "1" / "0" / "0").read_bytes()
    damage_file(pan / "1" / "0" / "0", "swap", other=pan / "2" / "0" / "0")
    with pytest.raises(DatasetError, match=r"seq_0002/data.zarr/pan: frame 1 does not match"):
        SequenceReader(seq_dir, verify=True).frame(1)
    (pan / "1" / "0" / "0").write_bytes(original)  # repaired: hashed again, and passes
    hashed.clear()
    SequenceReader(seq_dir, verify=True).frame(1)
    assert len(hashed) == 2 - 1  # the cube chunk is still known


def test_deep_check_needs_recorded_checksums(synthetic_dataset):
    meta_path = synthetic_dataset / "sequences" / "seq_0001" / "meta.json"
    meta = json.loads(meta_path.read_text())
    del meta["checksums"]
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match="no frame checksums recorded"):
        SequenceReader(meta_path.parent).check_integrity()
    meta["checksums"] = {"algorithm": "crc32", "cube": ["0"] * 4}
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match=r"checksums.pan must list 4"):
        SequenceReader(meta_path.parent).check_integrity()


@pytest.mark.parametrize(
    "name, ok",
    [
        ("seq_0001", True),
        ("building_test_000", True),
        ("a.b-c", True),
        ("x" * 128, True),
        ("x" * 129, False),
        ("..", False),
        ("../../x", False),
        ("a/b", False),
        ("a..b", False),
        (".tmp-x", False),
        ("-x", False),
        ("", False),
        ("a b", False),
        ("/abs", False),
        ("é", False),
        (3, False),
    ],
)
def test_one_name_rule(name, ok):
    assert is_safe_name(name) is ok
    if not ok:
        with pytest.raises(PathSafetyError, match="not a safe name"):
            check_name(name, "sequence id", "dataset.json")


def test_outputs_stay_inside_and_apart_from_sources(tmp_path):
    src = tmp_path / "ds"
    (src / "sequences").mkdir(parents=True)
    for bad in (src, src / "sequences", src / "sequences" / "x" / ".."):
        with pytest.raises(PathSafetyError, match="inside the source"):
            check_output_folder(bad, src)
    with pytest.raises(PathSafetyError, match="contains the source"):
        check_output_folder(tmp_path, src)
    (tmp_path / "link").symlink_to(src / "sequences")
    with pytest.raises(PathSafetyError, match="inside the source"):
        check_output_folder(tmp_path / "link", src)
    check_output_folder(tmp_path / "hot", src)
    assert child(tmp_path / "out", "a", "b.txt") == tmp_path / "out" / "a" / "b.txt"
    with pytest.raises(PathSafetyError, match="outside its output folder"):
        child(tmp_path / "out", "..", "x")


def test_unsafe_ids_are_refused_where_they_are_read_and_written(synthetic_dataset, tmp_path):
    arrays = {"cube": ArraySpec((4, 4, 25), "uint16"), "pan": ArraySpec((8, 8), "uint16")}
    with pytest.raises(PathSafetyError):
        SequenceWriter(tmp_path, "../escape", {"wavelengths_nm": [0] * 25, "cube": {}}, 1, arrays)
    assert not (tmp_path / "escape").exists()
    idx_path = synthetic_dataset / "dataset.json"
    idx = json.loads(idx_path.read_text())
    idx["sequences"][0]["id"] = "../../x"
    idx_path.write_text(json.dumps(idx))
    with pytest.raises(PathSafetyError, match=r"dataset.json: sequence id '../../x'"):
        Dataset(synthetic_dataset)


def test_meta_id_must_be_the_folder_name(synthetic_dataset):
    meta_path = synthetic_dataset / "sequences" / "seq_0001" / "meta.json"
    meta = json.loads(meta_path.read_text())
    meta["id"] = "seq_0002"
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match=r"id 'seq_0002' is not the folder's name 'seq_0001'"):
        SequenceReader(meta_path.parent)


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda i: i["sequences"].append(dict(i["sequences"][0])), "listed more than once"),
        (lambda i: i["splits"].update(test=["seq_0001", "seq_9"]), "not in 'sequences'"),
        (lambda i: i["splits"].update(test="seq_0001"), "must be a list of sequence ids"),
        (lambda i: i.update(sequences={"id": "seq_0001"}), "must be a list of objects"),
        (lambda i: i["sequences"][0].pop("id"), r"sequences\[0\] has no 'id'"),
    ],
)
def test_index_consistency(synthetic_dataset, change, message):
    idx_path = synthetic_dataset / "dataset.json"
    idx = json.loads(idx_path.read_text())
    change(idx)
    idx_path.write_text(json.dumps(idx))
    with pytest.raises(DatasetError, match=message):
        Dataset(synthetic_dataset)


def test_index_frames_must_match_meta(synthetic_dataset):
    idx_path = synthetic_dataset / "dataset.json"
    idx = json.loads(idx_path.read_text())
    idx["sequences"][1]["frames"] = 30
    idx_path.write_text(json.dumps(idx))
    report = validate_dataset(synthetic_dataset)
    assert "listed with 30 frames, meta.json has 3" in report.problems["seq_0002"]


@pytest.mark.parametrize(
    "column, value, message",
    [
        ("absent", 2, "'absent' must be 0 or 1"),
        ("OCC", 7, "'OCC' must be 0 or 1"),
        ("visible_fraction", 5.0, r"'visible_fraction' must be in \[0, 1\]"),
        ("visible_fraction", -0.1, r"'visible_fraction' must be in \[0, 1\]"),
        ("range_m", -1.0, "'range_m' must be >= 0"),
        ("x", 1000.0, "visible box .* lies outside the 16x12 frame"),
        ("amodal_y", -1000.0, "amodal box .* lies outside the 16x12 frame"),
    ],
)
def test_groundtruth_column_domains(synthetic_dataset, column, value, message):
    gt_path = synthetic_dataset / "sequences" / "seq_0001" / "groundtruth.csv"
    df = pd.read_csv(gt_path)
    df[column] = df[column].astype(type(value))
    df.loc[1, column] = value
    df.to_csv(gt_path, index=False)
    with pytest.raises(DatasetError, match=rf"groundtruth.csv: row 3: {message}"):
        SequenceReader(gt_path.parent)


def test_absent_rows_are_zero(synthetic_dataset):
    gt_path = synthetic_dataset / "sequences" / "seq_0001" / "groundtruth.csv"
    df = pd.read_csv(gt_path)
    df.loc[2, "absent"] = 1  # box and visible fraction left as for a present target
    df.to_csv(gt_path, index=False)
    with pytest.raises(DatasetError, match="row 4: absent, but its visible box"):
        SequenceReader(gt_path.parent)


def test_groundtruth_helpers():
    df = gtmod.to_frame([gtmod.empty_row(0), {**gtmod.empty_row(1), "absent": 0, "w": 2, "h": 3}])
    scored = gtmod.scored_boxes(df)
    assert np.isnan(scored[0]).all() and scored[1].tolist() == [0, 0, 2, 3]
    assert gtmod.init_frame(gtmod.boxes(df), df["absent"].to_numpy()) == 1
    assert gtmod.init_frame(np.zeros((3, 4))) is None
    assert gtmod.present(scored).tolist() == [False, True]


def test_dataset_identity_ignores_the_path(synthetic_dataset, tmp_path):
    moved = tmp_path / "moved"
    shutil.copytree(synthetic_dataset, moved)
    a, b = dataset_identity(synthetic_dataset), dataset_identity(moved)
    assert a["path"] != b["path"] and same_dataset(a, b)
