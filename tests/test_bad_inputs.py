"""Bad input gets one line, exit code 2, and no traceback (issue 13, part 3): the list of
benchmarks/bad_inputs.py, which also prints docs/reliability.md's table."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import bad_inputs  # noqa: E402

pytestmark = pytest.mark.cli


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad")
    bad_inputs.prepare(d)
    return d, bad_inputs.inputs(d)


@pytest.mark.parametrize("k", range(46))
def test_bad_input_is_one_line(folder, k):
    d, cases = folder
    assert len(cases) == 46
    cat, argv, words = cases[k]
    code, err = bad_inputs.run_one(argv)
    assert bad_inputs.judge(code, err, words) == "one-line", (cat, argv, code, err)
