"""Hostile model files (issue 22): the DQN zip, the Q-ANN's .pt and the Q-table's npz are refused
from their declared sizes (zip directory, member sizes, .npy headers, net_arch) before anything
that large is read or built, and bad fields are one line naming the file and the field."""

import io
import json
import struct
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from qann_pipeline.envs.observation import input_bounds
from qann_pipeline.learners.ann import QANN, ModelFileError, load_model, save_model
from qann_pipeline.learners.dqn import DQNFileError, load_policy
from qann_pipeline.learners.qtable import QTable, QTableError, load_qtable
from qann_pipeline.learners.quantize import QuantizationConfig

ROOT = Path(__file__).resolve().parents[1]
LOW, HIGH = input_bounds((0.1, 5.0), 14.0)


# -- building hostile files ----------------------------------------------------------------------


def rewrite(src: Path, dst: Path, replace: dict | None = None, drop=(), add=()) -> Path:
    """A copy of zip ``src``: members' bytes replaced (name -> bytes), some dropped, ``add``
    writers (called with the open output zip) appended."""
    replace = replace or {}
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            if info.filename not in drop:
                zout.writestr(info.filename, replace.get(info.filename, zin.read(info)))
        for write in add:
            write(zout)
    return dst


def bomb(name: str, nbytes: int, prefix: bytes = b""):
    """A writer of member ``name``: ``prefix`` then zeros, ``nbytes`` in all, deflated (about
    1,000 to 1), streamed so that the test never holds it."""
    def write(zout: zipfile.ZipFile) -> None:
        info = zipfile.ZipInfo(name)
        info.compress_type = zipfile.ZIP_DEFLATED
        with zout.open(info, "w", force_zip64=True) as fh:
            fh.write(prefix)
            left, chunk = nbytes - len(prefix), bytes(1 << 20)
            while left > 0:
                fh.write(chunk[: min(left, len(chunk))])
                left -= len(chunk)
    return write


def flip_member_bytes(src: Path, dst: Path, name: str) -> Path:
    """``src`` with the first bytes of member ``name``'s (compressed) data inverted."""
    data = bytearray(src.read_bytes())
    with zipfile.ZipFile(src) as zf:
        info = zf.getinfo(name)
    name_len, extra_len = struct.unpack_from("<HH", data, info.header_offset + 26)  # the local header's own
    start = info.header_offset + 30 + name_len + extra_len
    for k in range(start, start + min(info.compress_size, 32)):
        data[k] ^= 0x55
    dst.write_bytes(bytes(data))
    return dst


def patch_directory(src: Path, dst: Path, name: str, flags: int | None = None, method: int | None = None) -> Path:
    """``src`` with member ``name``'s general-purpose flags or compression method changed in the
    zip's central directory (what zipfile reads them from)."""
    data = bytearray(src.read_bytes())
    with zipfile.ZipFile(src) as zf:
        at = zf.start_dir
    while data[at: at + 4] == b"PK\x01\x02":
        n_name, n_extra, n_comment = struct.unpack_from("<HHH", data, at + 28)
        if data[at + 46: at + 46 + n_name].decode() == name:
            for offset, value in ((8, flags), (10, method)):
                if value is not None:
                    struct.pack_into("<H", data, at + offset, value)
        at += 46 + n_name + n_extra + n_comment
    dst.write_bytes(bytes(data))
    return dst


def one_line(err) -> str:
    text = str(err.value)
    assert "\n" not in text
    return text


# -- the DQN zip ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def dqn_zip(tmp_path_factory) -> Path:
    """A real (untrained) DQN zip in the pipeline's format, net_arch [8], built with save_dqn."""
    from stable_baselines3 import DQN

    from qann_pipeline.envs.config import EnvConfig
    from qann_pipeline.envs.reward import RewardConfig
    from qann_pipeline.learners.dqn import save_dqn
    from qann_pipeline.learners.sb3_env import training_env
    from qann_pipeline.worlds import Task, World

    world = World((10.0, 10.0), (), (Task((2.0, 2.0), 0.0, (8.0, 8.0)),))
    model = DQN("MlpPolicy", training_env([world], EnvConfig(), RewardConfig(), 1, LOW, HIGH), device="cpu", seed=0,
                buffer_size=100, learning_starts=10, policy_kwargs={"net_arch": [8]})
    path = tmp_path_factory.mktemp("dqn") / "dqn.zip"
    save_dqn(model, path, LOW, HIGH, [8])
    return path


def meta_of(path: Path) -> dict:
    with zipfile.ZipFile(path) as zf:
        return json.loads(zf.read("qann_meta.json"))


def with_meta(dqn_zip: Path, dst: Path, meta) -> Path:
    text = meta if isinstance(meta, str) else json.dumps(meta)
    return rewrite(dqn_zip, dst, replace={"qann_meta.json": text.encode()})


def test_a_policy_bomb_is_refused_from_its_declared_size(dqn_zip, tmp_path):
    # 8 MiB of zeros in 8 KB: over what net_arch [8] can hold (2 x 124 parameters x 8 bytes + 64 KiB)
    bad = rewrite(dqn_zip, tmp_path / "bomb.zip", drop=("policy.pth",), add=(bomb("policy.pth", 8 << 20),))
    assert bad.stat().st_size < 100_000
    with pytest.raises(DQNFileError) as err:
        load_policy(bad)
    assert one_line(err) == (f"{bad}: policy.pth: 8,388,608 bytes uncompressed, over the limit of 67,520 bytes for "
                             "net_arch [8] (2 x 124 parameters x 8 bytes + 65,536)")


@pytest.mark.parametrize("arch,message", [
    ([-1], "net_arch[0] is -1, expected an integer in [1, 4096]"),
    ([5000], "net_arch[0] is 5000, expected an integer in [1, 4096]"),
    ([8.5], "net_arch[0] is 8.5, expected an integer in [1, 4096]"),
    ([True], "net_arch[0] is True, expected an integer in [1, 4096]"),
    ("64", "net_arch must be a list of at most 8 layer sizes, got '64'"),
    ([8] * 9, "net_arch must be a list of at most 8 layer sizes, got [8, 8, 8, 8, 8, 8, ...]"),
    ([2048, 2048], "net_arch [2048, 2048] has 4,227,076 parameters, over the limit of 2,000,000"),
])
def test_net_arch_is_checked_before_any_network_is_built(dqn_zip, tmp_path, arch, message):
    bad = with_meta(dqn_zip, tmp_path / "arch.zip", {**meta_of(dqn_zip), "net_arch": arch})
    with pytest.raises(DQNFileError) as err:
        load_policy(bad)
    assert one_line(err) == f"{bad}: qann_meta.json: {message}"


def test_the_stored_tensors_are_checked_against_net_arch(dqn_zip, tmp_path):
    bad = with_meta(dqn_zip, tmp_path / "wider.zip", {**meta_of(dqn_zip), "net_arch": [16]})  # policy.pth is [8]
    with pytest.raises(DQNFileError) as err:
        load_policy(bad)
    assert one_line(err) == (f"{bad}: policy.pth: q_net.q_net.0.weight has shape (8, 10), expected (16, 10) for "
                             "net_arch [16]")


def test_non_finite_dqn_weights_are_refused(dqn_zip, tmp_path):
    with zipfile.ZipFile(dqn_zip) as zf:
        state = torch.load(io.BytesIO(zf.read("policy.pth")), weights_only=True)
    state["q_net.q_net.2.bias"][1] = float("inf")
    buf = io.BytesIO()
    torch.save(state, buf)
    bad = rewrite(dqn_zip, tmp_path / "inf.zip", replace={"policy.pth": buf.getvalue()})
    with pytest.raises(DQNFileError) as err:
        load_policy(bad)
    assert one_line(err) == f"{bad}: policy.pth: q_net.q_net.2.bias[1] holds non-finite values (inf)"


def _equal_bounds(m):
    m["input_high"][3] = m["input_low"][3]


def _nan_bound(m):
    m["input_low"][2] = float("nan")


def _huge_span(m):
    m["input_low"], m["input_high"] = [-1e308] * 10, [1e308] * 10


@pytest.mark.parametrize("change,message", [
    (_equal_bounds, "input_high[3] = 0.1 is not above input_low[3] = 0.1: the input scaling divides by their "
                    "difference"),
    (_nan_bound, "input_low[2] is nan, expected a finite number"),
    (_huge_span, "input_high[0] = 1e+308 is not above input_low[0] = -1e+308: the input scaling divides by their "
                 "difference"),
    (lambda m: m.update(input_low="0123456789"), "input_low must be a list of 10 numbers, got '0123456789'"),
    (lambda m: m.update(input_high=[5.0] * 9), "input_high must be a list of 10 numbers, got [5.0, 5.0, 5.0, 5.0, "
                                               "5.0, 5.0, ...]"),
    (lambda m: m.update(input_high=[None] * 10), "input_high[0] is None, expected a finite number"),
    (lambda m: m["input_low"].__setitem__(0, 10**400), "input_low[0] is 100000000000000000...0000000000000000000, "
                                                      "expected a finite number"),
    (lambda m: m.update(format="qann-dqn/0"), "format is 'qann-dqn/0', expected 'qann-dqn/1'"),
])
def test_every_meta_field_is_checked(dqn_zip, tmp_path, change, message):
    meta = meta_of(dqn_zip)
    change(meta)
    bad = with_meta(dqn_zip, tmp_path / "meta.zip", meta)
    with pytest.raises(DQNFileError) as err:
        load_policy(bad)
    assert one_line(err) == f"{bad}: qann_meta.json: {message}"


@pytest.mark.parametrize("text,message", [
    ("[1, 2]", "must be a JSON object, got list"),
    ('{"format": "qann-dqn/1", "net_arch": [8], "net_arch": [9]}',
     "not valid JSON (ValueError: duplicate key 'net_arch')"),
    ("[" * 30_000 + "]" * 30_000, "not valid JSON (RecursionError: maximum recursion depth exceeded"),
])
def test_a_meta_of_the_wrong_shape_is_one_line(dqn_zip, tmp_path, text, message):
    bad = with_meta(dqn_zip, tmp_path / "meta.zip", text)
    with pytest.raises(DQNFileError) as err:
        load_policy(bad)
    assert one_line(err).startswith(f"{bad}: qann_meta.json: {message}")


def test_a_zip_directory_is_bounded_before_it_is_parsed(dqn_zip, tmp_path):
    many = rewrite(dqn_zip, tmp_path / "many.zip",
                   add=(lambda z: [z.writestr(zipfile.ZipInfo(f"{k}"), b"") for k in range(100)],))
    with pytest.raises(DQNFileError) as err:
        load_policy(many)
    assert one_line(err) == f"{many}: 107 zip members, over the limit of 64"
    names = [f"{k:03d}" + "x" * 29_997 for k in range(40)]  # 40 entries of 30,000-character names: 1.2 MB
    long_names = rewrite(dqn_zip, tmp_path / "names.zip", add=(lambda z: [z.writestr(n, b"") for n in names],))
    with pytest.raises(DQNFileError) as err:
        load_policy(long_names)
    assert one_line(err).startswith(f"{long_names}: a zip directory of 1,2")
    assert one_line(err).endswith("bytes, over the limit of 1,048,576 bytes")


def test_a_hostile_member_name_is_never_extracted_and_stays_one_line(dqn_zip, tmp_path):
    name = "../../../../evil\nname.pth"
    bad = rewrite(dqn_zip, tmp_path / "traversal.zip", add=(bomb(name, 40 << 20),))
    with pytest.raises(DQNFileError) as err:
        load_policy(bad)
    assert one_line(err) == (f"{bad}: '../../../../evil\\nname.pth': 41,943,040 bytes uncompressed, over the limit "
                             "of 32,065,536 bytes (the largest net_arch a DQN file may declare: 2,000,000 parameters)")
    for base in (tmp_path, *tmp_path.parents[:4], Path.cwd(), *Path.cwd().parents[:4]):  # where ../ could reach
        assert not (base / "evil\nname.pth").exists()


def test_a_damaged_deflate_stream_is_one_line(dqn_zip, tmp_path):
    bad = flip_member_bytes(dqn_zip, tmp_path / "flipped.zip", "policy.pth")
    with pytest.raises(DQNFileError) as err:
        load_policy(bad)
    assert one_line(err).startswith(f"{bad}: unreadable DQN model file, truncated or altered (error: Error -3 while "
                                    "decompressing data")


@pytest.mark.slow
def test_qann_evaluate_refuses_a_bad_dqn_in_one_line(dqn_zip, tmp_path):
    folder = tmp_path / "models"
    folder.mkdir()
    with_meta(dqn_zip, folder / "dqn.zip", {**meta_of(dqn_zip), "net_arch": [-1]})
    qann = Path(sys.executable).with_name("qann")
    proc = subprocess.run([str(qann), "evaluate", "--worlds", str(ROOT / "examples/worlds/office.json"), "--models",
                           str(folder), "--methods", "dqn", "--out", str(tmp_path / "out"), "-q"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [
        f"error: {folder / 'dqn.zip'}: qann_meta.json: net_arch[0] is -1, expected an integer in [1, 4096]"]


@pytest.mark.slow
def test_qann_evaluate_checks_the_models_before_the_worlds(dqn_zip, tmp_path):
    """A bad model file is refused before any world is read and planned (a large map can take
    seconds): with a broken world and `--on-invalid refuse` beside it, the model's line is the one
    (before: the world's)."""
    folder = tmp_path / "models"
    folder.mkdir()
    with_meta(dqn_zip, folder / "dqn.zip", {**meta_of(dqn_zip), "net_arch": [-1]})
    broken = tmp_path / "broken.json"
    broken.write_text('{"schema": "qann-world/1", "size": [10, 10], "obstacles": [')
    qann = Path(sys.executable).with_name("qann")
    proc = subprocess.run([str(qann), "evaluate", "--worlds", str(broken), "--on-invalid", "refuse", "--models",
                           str(folder), "--methods", "dqn", "--out", str(tmp_path / "out"), "-q"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [
        f"error: {folder / 'dqn.zip'}: qann_meta.json: net_arch[0] is -1, expected an integer in [1, 4096]"]


# -- the Q-ANN's .pt -------------------------------------------------------------------------------


@pytest.fixture
def qann_pt(tmp_path) -> Path:
    torch.manual_seed(0)
    path = tmp_path / "qann.pt"
    save_model(QANN(8, LOW, HIGH), path, extra={"seed": 0})
    return path


def record(path: Path, suffix: str) -> str:
    with zipfile.ZipFile(path) as zf:
        return next(n for n in zf.namelist() if n.endswith(suffix))


def test_a_pt_record_bomb_is_refused_from_its_declared_size(qann_pt, tmp_path):
    name = record(qann_pt, "/data/0")
    bad = rewrite(qann_pt, tmp_path / "bomb.pt", drop=(name,), add=(bomb(name, 2 << 20),))
    with pytest.raises(ModelFileError) as err:
        load_model(bad)
    assert one_line(err) == (f"{bad}: {name}: 2,097,152 bytes uncompressed, over the limit of 1,048,576 bytes (a "
                             "model of 1,000 hidden units holds under 100 KB)")


def test_a_pt_file_over_the_size_limit_is_not_read(tmp_path):
    big = tmp_path / "big.pt"
    torch.save({"format": "qann-ann/2", "weights": torch.zeros(1_200_000)}, big)  # 4.8 MB
    with pytest.raises(ModelFileError) as err:
        load_model(big)
    assert one_line(err) == f"{big}: over the limit of 4,194,304 bytes for a model file"


def test_a_pt_in_torch_s_legacy_format_is_never_unpickled(qann_pt, tmp_path):
    legacy = tmp_path / "legacy.pt"
    torch.save(torch.load(qann_pt, weights_only=True), legacy, _use_new_zipfile_serialization=False)
    with pytest.raises(ModelFileError) as err:
        load_model(legacy)
    assert one_line(err) == (f"{legacy}: not a model saved by this project: not a zip archive (torch's format), so "
                             "it is never unpickled")


def test_a_pt_with_a_bad_crc_is_refused(qann_pt, tmp_path):
    bad = flip_member_bytes(qann_pt, tmp_path / "flipped.pt", record(qann_pt, "/data/0"))
    with pytest.raises(ModelFileError) as err:
        load_model(bad)
    assert one_line(err) == (f"{bad}: unreadable model file, truncated or altered (BadZipFile: Bad CRC-32 for file "
                             f"'{record(qann_pt, '/data/0')}')")


def _set(key, index, value):
    def change(payload):
        payload["state_dict"][key][index] = value
    return change


@pytest.mark.parametrize("change,message", [
    (_set("input_high", 3, LOW[3]), "state_dict.input_high[3] = 0.1 is not above input_low[3] = 0.1: the input map "
                                    "divides by their difference"),
    (_set("input_high", 9, -4.0), "state_dict.input_high[9] = -4 is not above input_low[9] = -3.14159: the input map "
                                  "divides by their difference"),
    (_set("input_low", 2, float("nan")), "state_dict.input_low[2] holds non-finite values (nan)"),
    (_set("input_log", 0, 0.5), "state_dict.input_log must hold 0 or 1"),
    (lambda p: p["state_dict"].update(score_scale=torch.tensor(-1.0)), "state_dict.score_scale must be > 0, got -1"),
    (lambda p: p["state_dict"].update(prototypes=torch.zeros(5, 9)),
     "inconsistent model file: state_dict.prototypes has shape (5, 9), expected (5, 8) for n_hidden 8"),
    (lambda p: p["state_dict"].update(prototypes=torch.zeros(5, 8, dtype=torch.int64)),
     "inconsistent model file: state_dict.prototypes is not a float tensor"),
    (lambda p: p.update(arch=[10, 8, 5]), "inconsistent model file: arch must be a dict, got list"),
    (lambda p: p["arch"].update(n_hidden=5000), "inconsistent model file: arch.n_hidden is 5000, expected an integer "
                                                "in [1, 1000]"),
    (lambda p: p["arch"].update(n_hidden="8"), "inconsistent model file: arch.n_hidden is '8', expected an integer "
                                               "in [1, 1000]"),
    (lambda p: p.update(meta=[1, 2]), "meta must be a dict, got list"),
])
def test_every_pt_field_is_checked(qann_pt, tmp_path, change, message):
    payload = torch.load(qann_pt, weights_only=True)
    change(payload)
    bad = tmp_path / "bad.pt"
    torch.save(payload, bad)
    with pytest.raises(ModelFileError) as err:
        load_model(bad)
    assert one_line(err) == f"{bad}: {message}"


# -- the Q-table's npz -----------------------------------------------------------------------------


@pytest.fixture
def qtable_npz(tmp_path) -> Path:
    n = 2304  # the paper's quantization
    path = tmp_path / "qtable.npz"
    QTable(np.zeros((n, 4)), np.zeros((n, 4), np.int64), QuantizationConfig(), np.zeros((3, 10), np.float32),
           np.zeros((3, 3), np.int64), np.zeros(3, np.int8), np.zeros((n, 10)), np.zeros(n, np.int64)).save(path)
    return path


def npy(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, array, allow_pickle=False)
    return buf.getvalue()


def npy_header(shape, descr: str = "<f8") -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": False, "shape": shape})
    return buf.getvalue()


def test_an_npz_member_bomb_is_refused_from_its_declared_size(qtable_npz, tmp_path):
    header = npy_header((2304, 4))
    bad = rewrite(qtable_npz, tmp_path / "bomb.npz", drop=("q.npy",), add=(bomb("q.npy", 8 << 20, header),))
    with pytest.raises(QTableError) as err:
        load_qtable(bad)
    assert one_line(err) == (f"{bad}: q.npy: 8,388,608 bytes uncompressed, over the limit of 139,264 bytes for shape "
                             "(2304, 4)")


def test_an_npy_header_is_checked_before_its_array_is_allocated(qtable_npz, tmp_path):
    bad = rewrite(qtable_npz, tmp_path / "lie.npz", replace={"q.npy": npy_header((10**12, 4)) + bytes(64)})
    with pytest.raises(QTableError) as err:  # numpy would allocate 29 TiB for it
        load_qtable(bad)
    assert one_line(err) == f"{bad}: q has shape (1000000000000, 4), expected (2304, 4) for quantization 'paper'"


@pytest.mark.parametrize("member,value,message", [
    ("visits.npy", np.zeros((2304, 4)), "visits has dtype float64, expected signed integers or unsigned integers of "
                                        "at most 8 bytes"),
    ("sonar_edges.npy", np.linspace(0.2, 4.0, 100), "sonar_edges has shape (100,), expected (n,) with n <= 64"),
    ("sonar_edges.npy", np.linspace(0.2, 4.0, 63), "quantization 'paper' has 2,533,274,790,395,904 states, over "
                                                   "the limit of 1,000,000"),
    ("bearing_signed.npy", np.array([True, False]), "bearing_signed must be a single value"),
])
def test_every_npz_array_is_checked_from_its_header(qtable_npz, tmp_path, member, value, message):
    bad = rewrite(qtable_npz, tmp_path / "bad.npz", replace={member: npy(value)})
    with pytest.raises(QTableError) as err:
        load_qtable(bad)
    assert one_line(err) == f"{bad}: {message}"


def test_npz_member_counts_and_damage_are_one_line(qtable_npz, tmp_path):
    many = rewrite(qtable_npz, tmp_path / "many.npz",
                   add=(lambda z: [z.writestr(f"extra_{k}.npy", npy(np.zeros(1))) for k in range(60)],))
    with pytest.raises(QTableError) as err:
        load_qtable(many)
    assert one_line(err) == f"{many}: 72 zip members, over the limit of 64"
    flipped = flip_member_bytes(qtable_npz, tmp_path / "flipped.npz", "q.npy")
    with pytest.raises(QTableError) as err:
        load_qtable(flipped)
    assert one_line(err).startswith(f"{flipped}: unreadable Q-table file, truncated or altered (error: Error -3 "
                                    "while decompressing data")



# -- damage that a fuzzer found (6,000 altered files: each loads or is refused in one line) -------


def _cut_pickle(keep):
    def make(path: Path, dst: Path) -> Path:
        name = record(path, "/data.pkl")
        with zipfile.ZipFile(path) as zf:
            pickled = zf.read(name)
        return rewrite(path, dst, replace={name: keep(pickled)})
    return make


def _bad_npy_header(path: Path, dst: Path) -> Path:
    text = "{'descr': '<f8', 'fortran_order': False, 'shape': ((2304, 4), }"  # an unclosed parenthesis
    header = b"\x93NUMPY\x01\x00" + struct.pack("<H", 118) + text.ljust(117).encode() + b"\n"
    return rewrite(path, dst, replace={"q.npy": header + bytes(2304 * 4 * 8)})


@pytest.mark.parametrize("model,make,message", [
    ("qann_pt", _cut_pickle(lambda b: b[:1]), "unreadable model file, truncated or altered (IndexError: index out of "
                                               "range)"),
    ("qann_pt", _cut_pickle(lambda b: b[:7]), "unreadable model file, truncated or altered (error: unpack requires a "
                                               "buffer of 4 bytes)"),
    ("qtable_npz", _bad_npy_header, "q.npy: not a .npy array (TokenError: ('EOF in multi-line statement', (2, 0)))"),
    ("qtable_npz", lambda p, d: patch_directory(p, d, "q.npy", method=99),
     "unreadable Q-table file, truncated or altered (NotImplementedError: That compression method is not supported)"),
    ("qtable_npz", lambda p, d: patch_directory(p, d, "q.npy", flags=1),
     "unreadable Q-table file, truncated or altered (RuntimeError: File 'q.npy' is encrypted, password required for "
     "extraction)"),
])
def test_damaged_files_are_one_line(request, tmp_path, model, make, message):
    path = request.getfixturevalue(model)
    load = {"qann_pt": load_model, "qtable_npz": load_qtable}[model]
    bad = make(path, tmp_path / f"damaged{path.suffix}")
    with pytest.raises((ModelFileError, QTableError)) as err:
        load(bad)
    assert one_line(err) == f"{bad}: {message}"
