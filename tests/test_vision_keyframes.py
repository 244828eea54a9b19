"""Key-frame sets: the shipped one, `keyframes check` on broken sets, writing, and the descriptor cache."""

import json
import os
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from nao_guide.core.instrument import load_instrument
from nao_guide.core.tomlfile import FileProblem
from nao_guide.core.vision import check_keyframe_set, load_keyframe_set, thesis_calibration
from nao_guide.core.vision.features import FeatureConfig
from nao_guide.core.vision.keyframes import (
    INDEX_FILE,
    KeyFrame,
    dumps,
    find_keyframe_set,
    is_shipped,
    new_keyframe_set,
    save_keyframe_set,
    shipped_root,
    write_image,
)
from nao_guide.core.vision.reference import clear_memory_cache, make_reference
from nao_guide.robot.sim.keyframe_capture import THESIS_LIGHTING


@pytest.fixture(scope="module")
def shipped():
    return load_keyframe_set("default")


@pytest.fixture
def copy(tmp_path, shipped):
    """A writable copy of the shipped set with three key-frames, to break."""
    folder = tmp_path / "room"
    folder.mkdir()
    data = json.loads(shipped.index_path.read_text())
    data["keyframes"] = data["keyframes"][:3]
    for entry in data["keyframes"]:
        shutil.copy(shipped.folder / entry["image"], folder / entry["image"])
    (folder / INDEX_FILE).write_text(json.dumps(data, indent=2))
    return folder


def edit(folder, change):
    data = json.loads((folder / INDEX_FILE).read_text())
    change(data)
    (folder / INDEX_FILE).write_text(json.dumps(data, indent=2))


def errors(folder, **kw):
    return [p for p in check_keyframe_set(folder, **kw) if p.severity == "error"]


def test_the_shipped_set_is_the_thesis_ten_and_passes_its_check(shipped):
    assert find_keyframe_set("default") == shipped.folder and is_shipped(shipped.folder)
    assert shipped.folder.parent == shipped_root()
    assert sorted(f.lighting for f in shipped.frames) == sorted(THESIS_LIGHTING)
    assert all(shipped.image_path(f).is_file() and f.source == "simulation" for f in shipped.frames)
    assert check_keyframe_set("default") == []


def test_a_good_copy_passes(copy):
    assert errors(copy) == []


@pytest.mark.parametrize(("breakage", "expected"), [
    ("no_index", "missing"),
    ("bad_json", "not valid JSON"),
    ("missing_image", "listed but missing"),
    ("corner_outside", "outside the 640x480 image"),
    ("collinear", "on one line"),
    ("swapped", "order"),
    ("misplaced", "do not fit the instrument"),
    ("black_image", "features on the bars"),
    ("small_image", "is 320x240"),
    ("no_lighting", "'lighting' is missing"),
])
def test_a_broken_set_fails_its_check_with_the_reason(copy, breakage, expected):
    if breakage == "no_index":
        (copy / INDEX_FILE).unlink()
    elif breakage == "bad_json":
        (copy / INDEX_FILE).write_text('{\n  "format": "nao-guide key-frames 1",\n  "keyframes": [\n}\n')
    elif breakage == "missing_image":
        (copy / "north.png").unlink()
    elif breakage == "corner_outside":
        edit(copy, lambda d: d["keyframes"][0]["corners"].__setitem__(0, [-15.0, 240.0]))
    elif breakage == "collinear":
        edit(copy, lambda d: d["keyframes"][0].__setitem__("corners", [[100, 300], [200, 300], [300, 300],
                                                                      [400, 300]]))
    elif breakage == "swapped":
        edit(copy, lambda d: d["keyframes"][0].__setitem__("corners", [d["keyframes"][0]["corners"][i]
                                                                      for i in (1, 0, 2, 3)]))
    elif breakage == "misplaced":
        edit(copy, lambda d: d["keyframes"][0]["corners"][2].__setitem__(0, d["keyframes"][0]["corners"][2][0] - 40))
    elif breakage == "black_image":
        cv2.imwrite(str(copy / "north.png"), np.zeros((480, 640, 3), np.uint8))
    elif breakage == "small_image":
        cv2.imwrite(str(copy / "north.png"), np.zeros((240, 320, 3), np.uint8))
    elif breakage == "no_lighting":
        edit(copy, lambda d: d["keyframes"][0].pop("lighting"))
    problems = errors(copy)
    assert problems, breakage
    text = "\n".join(str(p) for p in problems)
    assert expected in text, text
    assert " -- " in text  # every error says what to do
    if breakage == "bad_json":
        assert f"{INDEX_FILE}:4:" in text  # and where


def test_a_calibration_mismatch_is_reported(copy):
    problems = errors(copy, calibration=thesis_calibration("v6"))
    assert len(problems) == 1 and "calibration mismatch" in str(problems[0]) and "capture" in problems[0].fix
    assert errors(copy, calibration=load_keyframe_set(copy).calibration) == []


def test_loading_a_broken_set_raises_a_file_problem(copy):
    (copy / "south.png").unlink()
    with pytest.raises(FileProblem, match=r"south\.png is listed but not in the folder"):
        load_keyframe_set(copy)
    with pytest.raises(FileProblem, match="capture one with"):
        load_keyframe_set(copy.parent / "nowhere")


def test_the_shipped_set_is_never_written(shipped):
    with pytest.raises(FileProblem, match="never changed"):
        save_keyframe_set(shipped)
    with pytest.raises(FileProblem, match="never changed"):
        write_image(shipped.folder, "x.png", np.zeros((4, 4, 3), np.uint8))


def test_a_new_set_round_trips_and_keeps_corner_pairs_on_one_line(tmp_path, shipped):
    kset = new_keyframe_set(tmp_path / "mine", shipped.calibration)
    frame = shipped.frames[0]
    write_image(kset.folder, "a.png", shipped.read_image(frame))
    kset.frames.append(KeyFrame("a.png", "lamp on the left", frame.corners, "annotated"))
    save_keyframe_set(kset)
    text = kset.index_path.read_text()
    assert '"corners": [[' in text and "]], " not in text.split('"corners"')[0]
    again = load_keyframe_set(tmp_path / "mine")
    assert again.frames[0].lighting == "lamp on the left"
    np.testing.assert_allclose(again.frames[0].corners, frame.corners, atol=1e-3)
    assert again.calibration.mismatch(shipped.calibration) is None
    assert dumps({"a": [[1, 2], [3, 4]]}) == '{\n  "a": [[1, 2], [3, 4]]\n}'


def test_descriptors_are_computed_once_and_cached_on_disk(tmp_path, shipped, monkeypatch):
    from nao_guide.core.vision import reference

    frame = shipped.frames[0]
    img = shipped.read_image(frame)
    calls = []
    real = reference.extract
    monkeypatch.setattr(reference, "extract", lambda *a, **k: calls.append(1) or real(*a, **k))
    args = (frame, shipped.calibration, load_instrument(), "clahe", FeatureConfig(), True)
    clear_memory_cache()
    first = make_reference(img, *args, cache_dir=tmp_path)
    assert len(calls) == 1 and list(tmp_path.glob("*.npz"))
    assert make_reference(img, *args, cache_dir=tmp_path) is first  # same process: from memory
    clear_memory_cache()
    again = make_reference(img, *args, cache_dir=tmp_path)  # a new process: from disk
    assert len(calls) == 1
    np.testing.assert_array_equal(again.features.descriptors, first.features.descriptors)
    changed = img.copy()
    changed[0, 0] ^= 255
    make_reference(changed, *args, cache_dir=tmp_path)  # another image is never served stale
    assert len(calls) == 2
    assert len(first.features) > 100 and np.all(np.isfinite(first.plane_xy))


def test_a_failed_cache_write_leaves_no_temporary_file(tmp_path, shipped):
    frame = shipped.frames[0]
    img = shipped.read_image(frame)
    args = (frame, shipped.calibration, load_instrument(), "clahe", FeatureConfig(), True)
    clear_memory_cache()
    make_reference(img, *args, cache_dir=tmp_path)
    (entry,) = tmp_path.glob("*.npz")
    entry.unlink()
    entry.mkdir()  # the rename over it fails: the cache is best effort, the temporary file must go
    (entry / "keep").write_text("")
    clear_memory_cache()
    ref = make_reference(img, *args, cache_dir=tmp_path)
    assert len(ref.features) > 100
    assert sorted(p.name for p in tmp_path.iterdir()) == [entry.name]


def test_key_frames_are_written_as_ordinary_files(tmp_path, shipped):
    path = write_image(tmp_path / "mine", "a.png", np.zeros((4, 4, 3), np.uint8))
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask
    assert [p.name for p in path.parent.iterdir()] == ["a.png"]


# --- the held-out room ------------------------------------------------------------------------------------
ROOM = Path(__file__).resolve().parents[1] / "nao_guide" / "data" / "keyframe_room.toml"


def test_the_shipped_set_was_captured_in_a_room_no_test_or_benchmark_evaluates_in(shipped):
    from nao_guide.bench.demo import random_scenario
    from nao_guide.bench.play import Conditions, trial_scenario
    from nao_guide.robot.sim.scenario import load_scenario

    room = load_scenario(ROOM)
    assert room.realism == "lab" and room.scene.seed is not None and room.instrument.height != 0.0
    held_out = {room.seed, room.scene.seed}
    assert not held_out & {0, *range(1, 100)}  # the seeds tests use
    for seed in range(3):  # the benchmarks' own seeds draw other rooms, however many trials they run
        assert not held_out & {trial_scenario(i, seed, Conditions())[0].seed for i in range(1200)}
        assert not held_out & {random_scenario(i, seed).seed for i in range(200)}
    literals = {str(s) for s in held_out}
    for test_file in Path(__file__).parent.glob("test_*.py"):
        text = test_file.read_text()
        assert not any(lit in text for lit in literals), f"{test_file.name} evaluates in the key-frame room"
    assert shipped.calibration.name.startswith("calibrated")  # the capturing robot's, measured in its room
