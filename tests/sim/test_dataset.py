"""Data sets on disk: determinism, workers, resume, refusal, bad input, training patches."""

import json

import numpy as np
import pytest

import sim.generate as gen
from conventions import Intrinsics
from sim.config import GenerationOptions
from sim.dataset import DatasetError, open_dataset, training_patches, write_png
from sim.generate import generate

N = 6


def _files(root):
    return {p.relative_to(root).as_posix(): p.read_bytes()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "A"
    generate("A", N, 3, out, workers=1, progress=False)
    return out


def test_layout_and_columns(reference):
    ds = open_dataset(reference)
    assert len(ds) == N and ds.set == "A"
    header = (reference / "labels.csv").read_text().splitlines()[0].split(",")
    assert header[:9] == ["index", "image", "mask", "set", "has_wire", "theta_deg", "lambda_px",
                          "wire_width_px", "depth_m"]
    # Every randomised parameter of a frame is in its row.
    for col in ("sun_elevation_deg", "cloud_cover", "view_psi_deg", "ae_band", "obstacle",
                "wet", "visibility_m", "focus_m", "jpeg_quality", "cam_velocity", "noise_seed"):
        assert col in header
    # and the camera's state of each frame, with the breakdowns' classes
    for col in ("exposure_s", "gain", "ae_error_ev", "motion_blur_px", "defocus_px",
                "blur_bucket", "defocus_bucket", "exposure_bucket", "weather", "light_bucket"):
        assert col in header
    m = json.loads((reference / "manifest.json").read_text())
    assert m["complete"] is True
    assert m["camera_intrinsics"] == pytest.approx(Intrinsics(320, 240, 60.0).as_dict())
    img, mask = ds.image(0), ds.mask(0)
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    assert set(np.unique(mask)) <= {0, 255}
    assert not (reference / ".parts").exists()


def test_same_seed_same_set_other_seed_other_set(reference, tmp_path):
    generate("A", N, 3, tmp_path / "again", progress=False)
    assert _files(tmp_path / "again") == _files(reference)
    generate("A", N, 4, tmp_path / "other", progress=False)
    a = (reference / "labels.csv").read_text()
    assert (tmp_path / "other" / "labels.csv").read_text() != a


def test_two_workers_equal_one(reference, tmp_path):
    generate("A", N, 3, tmp_path / "w2", workers=2, progress=False)
    assert _files(tmp_path / "w2") == _files(reference)


def test_interrupted_run_resumes_to_the_same_set(reference, tmp_path, monkeypatch):
    real = gen._render_one

    def dying(args):
        if args[2] == 3:
            raise KeyboardInterrupt
        return real(args)

    monkeypatch.setattr(gen, "_render_one", dying)
    with pytest.raises(KeyboardInterrupt):
        generate("A", N, 3, tmp_path / "cut", progress=False)
    # Nothing looks complete.
    assert json.loads((tmp_path / "cut" / "manifest.json").read_text())["complete"] is False
    assert not (tmp_path / "cut" / "labels.csv").exists()
    with pytest.raises(DatasetError, match="incomplete"):
        open_dataset(tmp_path / "cut")
    monkeypatch.setattr(gen, "_render_one", real)
    s = generate("A", N, 3, tmp_path / "cut", progress=False)
    assert s.skipped == 3 and s.rendered == N - 3
    assert _files(tmp_path / "cut") == _files(reference)


def test_refuses_to_write_over_another_set(reference):
    with pytest.raises(DatasetError, match="different data set"):
        generate("B", N, 3, reference, progress=False)
    again = generate("A", N, 3, reference, progress=False)
    assert again.rendered == 0


def test_a_complete_set_grows_to_the_set_generated_at_once(reference, tmp_path):
    # before: a larger --count over a complete set was refused as "a different data set"
    grown = tmp_path / "grown"
    generate("A", N - 2, 3, grown, progress=False)
    s = generate("A", N, 3, grown, workers=2, progress=False)
    assert (s.rendered, s.skipped) == (2, N - 2)
    assert (grown / "labels.csv").read_bytes() == (reference / "labels.csv").read_bytes()
    ds, ref = open_dataset(grown), open_dataset(reference)
    assert ds.manifest == ref.manifest and ds.manifest["count"] == N
    for i in (1, N - 1):  # one frame from before, one grown
        assert np.array_equal(ds.image(i), ref.image(i))
        assert np.array_equal(ds.mask(i), ref.mask(i))
    assert _files(grown) == _files(reference)  # every file, byte for byte, and nothing else


@pytest.mark.parametrize("dies_at", [N - 2, N - 1])  # before or after a new frame is written
def test_an_interrupted_growth_is_unfinished_and_resumes_to_the_same_set(
        reference, tmp_path, monkeypatch, dies_at):
    cut = tmp_path / "cut"
    generate("A", N - 2, 3, cut, progress=False)
    real = gen._render_one

    def dying(args):
        if args[2] == dies_at:
            raise KeyboardInterrupt
        return real(args)

    monkeypatch.setattr(gen, "_render_one", dying)
    with pytest.raises(KeyboardInterrupt):
        generate("A", N, 3, cut, progress=False)
    manifest = json.loads((cut / "manifest.json").read_text())
    assert manifest["count"] == N and manifest["complete"] is False
    assert not (cut / "labels.csv").exists()
    with pytest.raises(DatasetError, match="incomplete"):
        open_dataset(cut)
    # neither the old count nor a smaller one takes it back: only finishing does
    with pytest.raises(DatasetError, match=f"unfinished set of {N} frames.*--count {N}"):
        generate("A", N - 2, 3, cut, progress=False)
    monkeypatch.setattr(gen, "_render_one", real)
    s = generate("A", N, 3, cut, progress=False)
    assert s.rendered == N - dies_at
    assert _files(cut) == _files(reference)


def test_a_smaller_count_is_refused_and_changes_nothing(reference, refusal):
    before = _files(reference)
    # what the user needs: how many frames the set holds, and the --count to give
    with pytest.raises(DatasetError, match=rf"holds {N} frames.*give --count {N}"):
        generate("A", 4, 3, reference, progress=False)
    r = refusal("generate", "--set", "A", "--count", "4", "--seed", "3", "--out", reference)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and f"give --count {N}" in r.stderr
    assert _files(reference) == before


@pytest.mark.parametrize("change", ["set", "seed", "config"])
def test_growing_is_only_for_the_same_set(reference, change):
    args = {"set_name": "A", "seed": 3, "opts": None}
    if change == "set":
        args["set_name"] = "B"
    elif change == "seed":
        args["seed"] = 4
    else:
        args["opts"] = GenerationOptions(obstacle_fraction=0.5)
    before = _files(reference)
    with pytest.raises(DatasetError, match=rf"different data set \((.*, )?{change}(, .*)? differ"):
        generate(count=N + 2, out=reference, progress=False, **args)
    assert _files(reference) == before


@pytest.mark.parametrize("set_name, count, words", [("C", 2, "set must be one of A, B"),
                                                     ("A", 0, "count must be at least 1")])
def test_generate_refuses_a_bad_set_or_count(tmp_path, set_name, count, words):
    with pytest.raises(ValueError, match=words):
        generate(set_name, count, 1, tmp_path / "s", workers=1, progress=False)
    assert not (tmp_path / "s").exists()


def test_refuses_a_foreign_directory(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(DatasetError, match="not empty"):
        generate("A", N, 3, tmp_path, progress=False)


def test_corrupt_data_sets_are_reported(reference, tmp_path):
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(reference, bad)
    (bad / "manifest.json").write_text("{not json")
    with pytest.raises(DatasetError, match="corrupt"):
        open_dataset(bad)
    shutil.rmtree(bad)
    shutil.copytree(reference, bad)
    lines = (bad / "labels.csv").read_text().splitlines()
    (bad / "labels.csv").write_text("\n".join(lines[:-1]) + "\n")
    with pytest.raises(DatasetError, match="rows"):
        open_dataset(bad)
    with pytest.raises(DatasetError, match="does not exist"):
        open_dataset(tmp_path / "nowhere")
    with pytest.raises(DatasetError, match="is a file"):
        open_dataset(bad / "labels.csv")
    shutil.rmtree(bad)
    shutil.copytree(reference, bad)
    (bad / "images" / "000002.png").write_bytes(b"garbage")
    ds = open_dataset(bad)
    with pytest.raises(DatasetError, match="000002.png"):
        ds.image(2)
    # a frame or mask of another size (cropped, or from another camera) would be scored
    # against labels and a mask that are not its own
    write_png(bad / "images" / "000001.png", ds.image(0)[:100])
    write_png(bad / "masks" / "000003.png", ds.mask(0)[:, :200])
    with pytest.raises(DatasetError, match=r"000001\.png .*100x320.*240x320"):
        ds.image(1)
    with pytest.raises(DatasetError, match=r"000003\.png .*240x200"):
        ds.mask(3)


def test_a_frame_index_outside_the_set_says_how_many_frames_it_holds(reference):
    # before: "list index out of range"
    ds = open_dataset(reference)
    n = len(ds)
    assert np.array_equal(ds.image(-1), ds.image(n - 1))  # as a list counts
    for bad in (n, -n - 1, 99):
        with pytest.raises(IndexError, match=rf"no frame {bad} .*holds {n} frames"):
            ds.image(bad)
        with pytest.raises(IndexError, match=f"no frame {bad}"):
            ds.mask(bad)
    with pytest.raises(TypeError, match="integer.*str"):
        ds.image("1")
    assert np.array_equal(ds.image(np.int64(1)), ds.image(1))


def test_training_patches_follow_the_mask(reference):
    ds = open_dataset(reference)
    rng = np.random.default_rng(0)
    got = list(training_patches(ds, 12, rng, per_image=40))
    assert len(got) == N
    for _img, mask, boxes, labels, row in got:
        assert np.array_equal(mask, ds.mask(int(row["index"])))
        # each patch's label by the rule, read off the mask pixel by pixel: +1 when at least
        # half of it and its centre pixel are wire, -1 when no wire pixel lies within 3 px
        # (a quarter of its side) of it, 0 (left out) otherwise
        wire = mask > 127
        expect = []
        for r, c in boxes:
            if wire[r : r + 12, c : c + 12].mean() >= 0.5 and wire[r + 6, c + 6]:
                expect.append(1)
            else:
                expect.append(0 if wire[max(r - 3, 0) : r + 15, max(c - 3, 0) : c + 15].any()
                              else -1)
        assert np.array_equal(labels, expect)
        if row["has_wire"]:
            assert (labels == 1).sum() >= 5
        else:
            assert (labels == 1).sum() == 0
        assert (labels == -1).sum() >= 10


@pytest.mark.parametrize(
    "args, needle",
    [
        (["generate", "--set", "C", "--count", "3", "--seed", "1", "--out", "x"], "--set"),
        (["generate", "--set", "A", "--count", "0", "--seed", "1", "--out", "x"], "--count"),
        (["generate", "--set", "A", "--count", "two", "--seed", "1", "--out", "x"], "--count"),
        (["generate", "--set", "A", "--count", "3", "--seed", "-1", "--out", "x"], "--seed"),
        (["generate", "--set", "A", "--count", "3", "--seed", "1"], "--out"),
        (["generate", "--set", "A", "--count", "3", "--seed", "1", "--out", "x",
          "--workers", "0"], "--workers"),
        (["evaluate", "--data", "no/such/dir"], "does not exist"),
        (["nonsense"], "invalid choice"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(refusal, args, needle, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = refusal(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr
    assert "Traceback" not in r.stderr


def test_cli_refusal_is_one_line(cli, reference):
    r = cli("generate", "--set", "B", "--count", str(N), "--seed", "3", "--out", str(reference))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "different data set" in r.stderr


def test_a_set_of_the_hanging_robot_is_the_still_set_with_its_motion_recorded(reference,
                                                                            tmp_path):
    out = tmp_path / "hanging"
    generate("A", N, 3, out, workers=1, opts=GenerationOptions(motion="hanging"),
             progress=False)
    still, moving = open_dataset(reference), open_dataset(out)
    assert json.loads((out / "manifest.json").read_text())["config"]["motion"] == "hanging"
    for k in range(N):
        a, b = still.rows[k], moving.rows[k]
        for col in ("sun_elevation_deg", "view_psi_deg", "obstacle", "cam_velocity", "wet"):
            assert a[col] == b[col], (k, col)
        assert float(a["wind_mps"]) == 0.0 and float(b["wind_mps"]) > 0.0
        rise = float(b["vibration_amplitude_mm"]) * np.sin(np.radians(
            float(b["vibration_phase_deg"])))
        assert float(b["wire_offset_mm"]) == pytest.approx(rise, abs=1e-3)
    assert any(float(r["vibration_amplitude_mm"]) > 0 for r in moving.rows)
    before = _files(out)
    with pytest.raises(DatasetError, match=r"different data set \(config differ\)"):
        generate("A", N + 1, 3, out, workers=1, progress=False)  # a still frame's options
    assert _files(out) == before
    with pytest.raises(ValueError, match="motion must be one of still, hanging"):
        GenerationOptions(motion="swinging")
