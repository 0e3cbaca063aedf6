"""Every figure of the seed paper (Figs. 1-31), under both equation forms.

    python examples/paper/reproduce.py -o out/paper            # about 100 s on 2 cores
    python examples/paper/reproduce.py -o out/paper --quick    # reduced, about 35 s
    python examples/paper/reproduce.py -o out/paper --publish docs --force

Writes OUT/paper-reproduction.md (one row per figure: the seed's claim, chuteviz's numbers
under the printed and the consistent equations, the verdict and the reason), OUT/numbers.json,
OUT/figures/*.png, the MCAP log of every run it drew from in OUT/logs/, and the sweeps'
tables in OUT/sweeps/. docs/paper-reproduction.md is this script's output (--publish).
"""

import sys
from pathlib import Path

try:   # every figure needs it, so say so before anything runs
    import matplotlib  # noqa: F401
except ImportError:
    sys.exit("reproduce.py: the figures need matplotlib; install the plots extra: "
             "pip install -e '.[plots]'")

sys.path.insert(0, str(Path(__file__).parent))

import coning  # noqa: E402
import design  # noqa: E402
import droptest  # noqa: E402
import gusts  # noqa: E402
import maps  # noqa: E402
import pitch  # noqa: E402
from _paper import write_report  # noqa: E402

GROUPS = (pitch, coning, gusts, design, droptest, maps)

if __name__ == "__main__":
    write_report(GROUPS, __doc__)
