"""The shared read-or-raise helpers of pipeline files: every failure is a QcsaFormatError naming the file."""

import numpy as np
import pandas as pd
import pytest

from qcsa.admission.proposals import read_proposals
from qcsa.admission.storage import TableFormatError
from qcsa.calibration import CalibrationFormatError, FoldCalibration
from qcsa.gate.table import GateTableError, read_gate_table
from qcsa.io.errors import QcsaFormatError, SequenceFormatError
from qcsa.io.files import read_npz, read_parquet, require_columns, write_parquet
from qcsa.io.sequence import read_keyframes
from qcsa.labels import LabelsFormatError, ReferenceLabels
from qcsa.pgo.trajectories import TrajectoryFormatError, read_trajectories
from qcsa.scores.storage import ScoreFile, ScoreFormatError


@pytest.fixture
def parquet_file(tmp_path):
    path = tmp_path / "table.parquet"
    write_parquet(pd.DataFrame({"q": [3, 1], "score": [0.5, 0.25]}), path, metadata={"seq": "lib01", "n": 2})
    return path


@pytest.fixture
def npz_file(tmp_path):
    path = tmp_path / "arrays.npz"
    np.savez_compressed(path, grid=np.linspace(0.0, 1.0, 50), counts=np.array([4, 7]))
    return path


def truncated(path, tmp_path):
    """A copy of ``path`` cut to half its bytes (a job killed while writing without an atomic write)."""
    cut = tmp_path / f"cut-{path.name}"
    data = path.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    return cut


def test_every_format_error_is_a_qcsa_format_error():
    for error in (SequenceFormatError, TableFormatError, TrajectoryFormatError, GateTableError, LabelsFormatError,
                  CalibrationFormatError, ScoreFormatError):  # fmt: skip
        assert issubclass(error, QcsaFormatError) and issubclass(error, ValueError)


def test_parquet_round_trip_keeps_table_and_metadata(parquet_file):
    table, metadata = read_parquet(parquet_file, "test table")
    pd.testing.assert_frame_equal(table, pd.DataFrame({"q": [3, 1], "score": [0.5, 0.25]}))
    assert metadata == {"seq": "lib01", "n": 2}
    pd.DataFrame({"q": [1]}).to_parquet(parquet_file, index=False)
    assert read_parquet(parquet_file, "test table")[1] is None


def test_missing_parquet_names_the_file(tmp_path):
    path = tmp_path / "absent.parquet"
    with pytest.raises(QcsaFormatError, match=f"^{path}: test table not found$"):
        read_parquet(path, "test table")


def test_truncated_parquet_names_the_file(parquet_file, tmp_path):
    cut = truncated(parquet_file, tmp_path)
    with pytest.raises(GateTableError, match=f"^{cut}: not a readable parquet file"):
        read_parquet(cut, "gate table", GateTableError)


def test_missing_npz_names_the_file(tmp_path):
    path = tmp_path / "absent.npz"
    with pytest.raises(QcsaFormatError, match=f"^{path}: score file not found$"):
        read_npz(path, "score file", ("grid",))


def test_truncated_npz_names_the_file(npz_file, tmp_path):
    cut = truncated(npz_file, tmp_path)
    with pytest.raises(LabelsFormatError, match=f"^{cut}: not a readable .npz file"):
        read_npz(cut, "labels file", ("grid",), LabelsFormatError)


def test_npz_keys_are_checked_and_arrays_returned(npz_file):
    arrays = read_npz(npz_file, "arrays", ("grid", "counts"))
    np.testing.assert_array_equal(arrays["counts"], [4, 7])
    assert arrays["grid"].shape == (50,)
    with pytest.raises(ScoreFormatError, match=r"arrays\.npz: missing keys \['llr'\] \(expected \['grid', 'llr'\]\)"):
        read_npz(npz_file, "arrays", ("grid", "llr"), ScoreFormatError)


def test_require_columns_orders_and_names_missing(parquet_file):
    table, _ = read_parquet(parquet_file, "test table")
    assert list(require_columns(table, ("score", "q"), parquet_file).columns) == ["score", "q"]
    with pytest.raises(TableFormatError, match=r"table\.parquet: missing columns \['t'\]"):
        require_columns(table, ("q", "t"), parquet_file, TableFormatError)


@pytest.mark.parametrize(
    ("reader", "kind", "error"),
    [
        (read_keyframes, "parquet", SequenceFormatError),
        (read_gate_table, "parquet", GateTableError),
        (read_proposals, "parquet", TableFormatError),
        (read_trajectories, "parquet", TrajectoryFormatError),
        (ReferenceLabels.load, "npz", LabelsFormatError),
        (FoldCalibration.load, "npz", CalibrationFormatError),
        (ScoreFile.load, "npz", ScoreFormatError),
    ],
)
def test_pipeline_readers_raise_their_format_error(reader, kind, error, parquet_file, npz_file, tmp_path):
    cut = truncated(parquet_file if kind == "parquet" else npz_file, tmp_path)
    with pytest.raises(error, match=f"^{cut}: not a readable"):
        reader(cut)
    with pytest.raises(error, match="absent: .* not found"):
        reader(tmp_path / "absent")
