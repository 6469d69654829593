"""The NumPy peer and hafc agree on the shared scenario (one execution)."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import compare  # noqa: E402
import ffa_numpy  # noqa: E402


def test_the_peer_and_hafc_agree_within_the_stated_tolerance() -> None:
    tb = compare.scenario()
    peer = ffa_numpy.run(tb, 1)
    mine = compare.ours(tb, 1)
    assert len(peer["u"]) == len(mine["u"]) > 2000
    d = compare.agreement(peer, mine)
    assert compare.within(d), d
    # and the scenario is not trivial: the loop moves and corrects
    assert float(abs(mine["u"]).max()) > 0.1


def test_the_peer_refuses_what_it_does_not_model() -> None:
    tb = compare.scenario()
    tb.set("sensors.ideal", False)
    with pytest.raises(ValueError, match="sensors.ideal"):
        ffa_numpy.run(tb, 1)
    tb = compare.scenario()
    tb.set("timing.slaved_rate", 5.0)
    with pytest.raises(ValueError, match="timing.slaved_rate: the peer integrates without slaving"):
        ffa_numpy.run(tb, 1)
