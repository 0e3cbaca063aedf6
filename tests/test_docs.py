"""The README and docs/*.md run as written: every command in their code blocks, in order,
on a fresh copy of the repository, and every sample of printed output matches.

The README runs first, from scratch (its first command is the demo); then each docs page, in
the same copy, as a reader who has followed the README would. A command that the README or
an earlier page already ran, word for word, is not run again (its outputs are there, and the
overwrite rule would refuse it). A command is checked by the CLI's parser but not run when it
needs what a test machine does not have, and the page says so:

* ``# with a display`` in its comment (the native viewer, ``--live``), or a Dask scheduler;
* ``--serve-web`` (serves until stopped) and ``--connect`` (a viewer that is already running);
* the set-up commands themselves (``pip install``, ``python -m pytest``).

Benchmarks (``python benchmarks/...``) are timings, run by hand; here each is started with
``--help``, and what they check is tested by ``test_fuzz_mcap.py`` and ``test_bad_inputs.py``.
"""

from __future__ import annotations

import pytest
from docs_reader import PAGES, commands, printed_samples

pytestmark = [pytest.mark.cli, pytest.mark.slow]


def test_readme_runs_in_order_and_prints_what_it_shows(reader):
    """The README on a fresh copy: the demo, then every command below it, in order."""
    assert commands("README.md")[0][0] == "pip install -e . && chuteviz demo"
    reader.follow("README.md")
    print("\n".join(reader.timings))


@pytest.mark.parametrize("page", [p for p in PAGES if p != "README.md"])
def test_docs_page_runs_in_order_after_the_readme(page, reader):
    n = len(reader.timings)
    reader.follow(page)
    print("\n".join(reader.timings[n:]))


def test_every_documented_command_is_found():
    """The extraction above sees the commands (a change of code-block format would otherwise
    make the tests pass on nothing)."""
    assert len(commands("README.md")) >= 20
    assert sum(len(commands(p)) for p in PAGES) >= 60
    assert printed_samples("README.md")
