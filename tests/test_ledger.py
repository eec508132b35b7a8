"""What an auction peer's repeats owe the others: a state goes out again only while a peer
still at its step lacks it, and an acknowledgement goes out once, with the first repeat."""

from agents.peer import Ledger, owing
from base.messages import Bids


def test_a_state_is_repeated_until_every_peer_at_its_step_has_acknowledged_it():
    ledger = Ledger("obs1")
    mine = Bids("obs1", 5, offered=True, claimed=True, done=True, heard=["obs2", "obs3"])
    ledger.on_bids("", Bids("obs2", 5, offered=True, heard=[]))
    ledger.on_bids("", Bids("obs3", 5, offered=True, done=True, heard=["obs1"]))
    assert owing("obs1", mine, None, ["obs2", "obs3"], ledger) == "repeat"  # obs2 lacks it
    ledger.on_bids("", Bids("obs2", 5, offered=True, done=True, heard=["obs1"]))
    assert owing("obs1", mine, None, ["obs2", "obs3"], ledger) == "ack"  # ours not out yet
    assert owing("obs1", mine, mine, ["obs2", "obs3"], ledger) is None  # it went out: done


def test_a_state_not_done_is_repeated_and_a_peer_at_a_later_step_needs_nothing():
    ledger = Ledger("obs1")
    mine = Bids("obs1", 5, offered=True)
    ledger.on_bids("", Bids("obs2", 5, offered=True, done=True, heard=["obs1"]))
    assert owing("obs1", mine, mine, ["obs2"], ledger) == "repeat"  # our claim is to come
    ledger.on_bids("", Bids("obs2", 6, offered=True))  # obs2 has moved on without it
    assert owing("obs1", mine, mine, ["obs2"], ledger) is None
    assert owing("obs1", mine, None, [], ledger) is None  # alone: nobody to tell
