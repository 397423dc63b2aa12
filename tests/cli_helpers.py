"""Running the ``cbv`` command in-process and checking its one-line errors."""

from __future__ import annotations

from cbv_cosim.cli import main


def cbv(capsys, *args: str) -> tuple[int, str, str]:
    """Run ``cbv ARGS`` in-process; returns (status, stdout, stderr)."""
    status = main.main(list(args), standalone_mode=False)
    out, err = capsys.readouterr()
    return status, out, err


def assert_one_line_error(err: str, *fragments: str) -> None:
    """stderr is one ``cbv: error: ...`` line, no traceback, naming every fragment."""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("cbv: error: "), err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
