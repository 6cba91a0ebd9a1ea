"""Bad input raises flexcrank.Error (a ValueError) with the command line's message."""

import pytest

import flexcrank
from conftest import PAPER_RIG, cli


def cli_message(*args):
    r = cli(*args, check=False)
    assert r.returncode == 2, r.stderr
    line = r.stderr.strip().splitlines()[-1]
    assert line.startswith("error: ")
    return line[len("error: "):]


def test_error_is_a_value_error():
    assert issubclass(flexcrank.Error, ValueError)


def test_missing_rig_file():
    want = cli_message("simulate", "no-such-rig.toml")
    with pytest.raises(flexcrank.Error) as e:
        flexcrank.simulate("no-such-rig.toml")
    assert str(e.value) == want


def test_bad_override():
    want = cli_message("simulate", PAPER_RIG, "--set", "rod.length=-1.0")
    with pytest.raises(ValueError) as e:
        flexcrank.simulate(PAPER_RIG, set={"rod.length": -1.0})
    assert str(e.value) == want


def test_unknown_key():
    want = cli_message("simulate", PAPER_RIG, "--set", "rod.lenght=0.3")
    with pytest.raises(flexcrank.Error) as e:
        flexcrank.simulate(PAPER_RIG, set={"rod.lenght": 0.3})
    assert str(e.value) == want


def test_bad_compare_method():
    from conftest import PAPER_LENGTHS

    want = cli_message("compare", PAPER_LENGTHS, "--methods", "no-such", "--check")
    with pytest.raises(flexcrank.Error) as e:
        flexcrank.compare(PAPER_LENGTHS, methods=["no-such"])
    assert str(e.value) == want


def test_bad_problem_input():
    from conftest import PAPER_LENGTHS

    p = flexcrank.Problem(PAPER_LENGTHS)
    with pytest.raises(flexcrank.Error):
        p.residuals([0.05])
    with pytest.raises(flexcrank.Error):
        flexcrank.Problem("no-such-experiment.toml")


def test_responses_bad_design_is_named_with_its_field():
    want = cli_message("simulate", PAPER_RIG, "--set", "crank.length=-1.0")
    l1 = [0.05] * 7 + [-1.0] + [0.05] * 4
    with pytest.raises(flexcrank.Error) as e:
        flexcrank.responses(PAPER_RIG, {"crank.length": l1})
    assert str(e.value).startswith("design 7: "), str(e.value)
    assert str(e.value).endswith(want), str(e.value)


def test_responses_reports_the_first_failing_design_for_any_thread_count():
    # 600 designs (three chunks between Ctrl-C checks): design 257 fails the health
    # check (stability limit), 258 and 300 the rig's validation; 257 is reported.
    n = 600
    young = [2e11] * n
    young[257] = 1e16
    l1 = [0.05] * n
    l1[258] = -1.0
    l1[300] = -1.0
    want = "design 257: " + cli_message("simulate", PAPER_RIG, "--set", "rod.youngs_modulus=1e16")
    for threads in (1, 2, 8):
        with pytest.raises(flexcrank.Error) as e:
            flexcrank.responses(PAPER_RIG, {"rod.youngs_modulus": young, "crank.length": l1},
                                threads=threads)
        assert str(e.value) == want, threads
