"""Migration transports: the Migrant message and the in-process hub (btlang.evolution.transport)."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from btlang.evolution.individual import Individual, make_id, tree_text
from btlang.evolution.transport import InProcessHub, InProcessTransport, Migrant, TransportError
from btlang.parser import parse
from btlang.testing import trees


def migrant(source: int, serial: int, generation: int = 0) -> Migrant:
    tree = "(seq bfront (movcv vgoal 1 0))"
    return Migrant(source, make_id(source, serial), tree, 2, 0.25, 0.01, generation)


# No subnormals: once ti.init has run in the process (other tests), the CPU flushes them to
# zero, so float(text) cannot give them back; fitness values never are subnormal.
@settings(max_examples=30, deadline=None)
@given(tree=trees(), island=st.integers(0, 15), n=st.integers(1, 1000),
       mean=st.floats(-5, 5, allow_subnormal=False),
       var=st.floats(0, 10, allow_subnormal=False))
def test_migrant_json_round_trip(tree, island, n, mean, var):
    m = Migrant(island, make_id(island, n), tree_text(tree), n, mean, var, n // 2)
    back = Migrant.from_json(m.to_json())
    assert back == m
    assert parse(back.tree_text) == tree


def test_migrant_of_individual_and_nan():
    ind = Individual(make_id(2, 5), (), "init", parse("(seq bleft (movcv vgoal 1 30))"))
    m = Migrant.of(ind, island=2, generation=7)
    assert (m.source_island, m.id, m.generation, m.n_evals) == (2, ind.id, 7, 0)
    assert parse(m.tree_text) == ind.tree
    nan = Migrant(1, make_id(1, 1), "success", 1, math.nan, math.nan, 0)
    assert json.loads(nan.to_json())["mean"] is None  # JSON has no NaN
    with pytest.raises(TransportError, match="mean must be a number, found None"):
        Migrant.from_json(nan.to_json().encode())  # and an island never takes one in


@pytest.mark.parametrize("bad", ["", "[]", "{}", b"\xff\xfe",
                                 '{"kind": "btlang.migrant", "v": 1, "id": 3}'])
def test_malformed_messages_are_transport_errors(bad):
    with pytest.raises(TransportError, match="malformed migrant"):
        Migrant.from_json(bad)


def complete_message(**changes) -> str:
    """A valid migrant message with ``changes`` applied (a value of None drops the field):
    malformed in that one field only, so only the check of that field can reject it."""
    body = json.loads(migrant(1, 4, generation=3).to_json(sender="abc"))
    for name, value in changes.items():
        if value is None:
            body.pop(name)
        else:
            body[name] = value
    return json.dumps(body)


def test_complete_message_is_accepted():
    assert Migrant.from_json(complete_message()) == migrant(1, 4, generation=3)


@pytest.mark.parametrize("changes, reason", [
    ({"kind": "other"}, "not a btlang migrant"),
    ({"kind": None}, "not a btlang migrant"),
    ({"v": 2}, "message version 2, expected 1"),
    ({"v": 0}, "message version 0, expected 1"),
    ({"v": None}, "message version None, expected 1"),
    ({"v": True}, "message version True, expected 1"),  # JSON true equals 1 in Python
    ({"v": 1.0}, "message version 1.0, expected 1"),
])
def test_wrong_kind_or_version_is_rejected(changes, reason):
    with pytest.raises(TransportError, match=f"malformed migrant message: {reason}"):
        Migrant.from_json(complete_message(**changes))


def test_hub_delivers_to_every_other_island_in_publish_order():
    hub = InProcessHub()
    ends = [InProcessTransport(hub, i) for i in range(3)]
    ends[2].publish(migrant(2, 0))
    ends[0].publish(migrant(0, 0))
    ends[2].publish(migrant(2, 1))
    assert [m.id for m in ends[0].receive()] == [make_id(2, 0), make_id(2, 1)]
    assert [m.id for m in ends[1].receive()] == [make_id(2, 0), make_id(0, 0), make_id(2, 1)]
    assert [m.id for m in ends[2].receive()] == [make_id(0, 0)]
    assert all(e.receive() == [] for e in ends)  # drained


def test_hub_late_join_and_close():
    hub = InProcessHub()
    a = InProcessTransport(hub, 0)
    a.publish(migrant(0, 0))
    b = InProcessTransport(hub, 1)  # joins late: hears only what comes after
    a.publish(migrant(0, 1))
    assert [m.id for m in b.receive()] == [make_id(0, 1)]
    b.close()
    a.publish(migrant(0, 2))
    assert hub.islands == [0]
    with pytest.raises(TransportError, match="already on this hub"):
        InProcessTransport(hub, 0)
    b2 = InProcessTransport(hub, 1)  # a restarted island may rejoin
    a.publish(migrant(0, 3))
    assert [m.id for m in b2.receive()] == [make_id(0, 3)]
    with pytest.raises(TransportError, match="closed"):
        b.publish(migrant(1, 0))


# --- edges that mutation testing found unchecked (docs/testing.md) --------------------------
def test_the_sender_tag_travels_and_is_ignored_by_the_receiver():
    m = migrant(3, 7)
    tagged = m.to_json("abc123")
    assert json.loads(tagged)["sender"] == "abc123"
    assert "sender" not in json.loads(m.to_json())
    assert Migrant.from_json(tagged) == m


def test_a_migrant_of_an_individual_keeps_its_statistics_and_tree():
    ind = Individual(make_id(2, 5), (), "init", parse("(seq bfront (movcv vgoal 1 0))"), n_evals=4,
                     mean=0.31, var=0.02)
    m = Migrant.of(ind, 2, 9)
    assert (m.source_island, m.id, m.n_evals, m.mean, m.var, m.generation) == (2, ind.id, 4, 0.31, 0.02, 9)
    assert m.tree_text == tree_text(ind.tree)

    class Stored:  # a store row: the tree as text
        id, tree, n_evals, mean, var = make_id(2, 6), "(seq bleft success)", 1, 0.1, 0.0

    assert Migrant.of(Stored(), 2, 1).tree_text == "(seq bleft success)"


def test_unregistering_an_island_twice_or_never_registered_is_harmless():
    hub = InProcessHub()
    hub.register(1)
    hub.unregister(1)
    hub.unregister(1)
    hub.unregister(42)
    hub.register(1)  # the slot is free again
