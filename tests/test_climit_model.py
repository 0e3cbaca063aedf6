"""benchmarks/climit_model.c, chuteviz's kernel written again in C (issue 15's same-model
speed limit), computes what the kernel computes: same steps and RHS calls, same impact time,
and every output sample the same to the bit, at the benchmark's two settings. Reference: an
independent implementation (C, compiled by gcc); tolerance: none (bit-identical). If the
kernel's arithmetic changes, the port must change with it, or bench_climit.py would time a
different computation."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import chuteviz

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import bench_climit  # noqa: E402

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


@pytest.mark.parametrize("overrides", [
    {"solver.rtol": 1e-6, "solver.atol": 1e-6, "solver.max_step_s": 0.5,
     "solver.output_rate_hz": 0.01},   # the benchmark's integration-only run
    {},                                 # the full 20 Hz run, every column
], ids=["matched", "full"])
def test_the_c_port_computes_the_kernels_numbers_to_the_bit(tmp_path, overrides):
    case = chuteviz.load_case("pitch-10", overrides)
    traj = chuteviz.simulate(case)
    run, compare = bench_climit.model_runner(bench_climit.MODEL_SOURCE, tmp_path, case, traj,
                                             "case")
    what, same = compare()
    assert same, what
    figures = run()
    assert figures["steps"] == traj.solver.steps and figures["samples"] == len(traj)


def test_the_c_port_refuses_a_case_it_does_not_cover(tmp_path):
    case = chuteviz.load_case("pitch-10", {"wind.altitude_m": [0.0, 90000.0],
                                           "wind.east_m_s": [5.0, 5.0],
                                           "wind.north_m_s": [0.0, 0.0]})
    traj = chuteviz.simulate(case)
    run, _ = bench_climit.model_runner(bench_climit.MODEL_SOURCE, tmp_path, case, traj, "w")
    with pytest.raises(subprocess.CalledProcessError) as e:
        run()
    assert "covers a case without wind" in e.value.stderr
