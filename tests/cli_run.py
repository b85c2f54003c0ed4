"""The `axisrig` command run in the test's process: (exit code, stdout, stderr)."""
from axisrig.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err
