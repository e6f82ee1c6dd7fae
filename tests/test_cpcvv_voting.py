"""CP-CVV voting (Eq. 5-7) on fixed probabilities."""

import numpy as np

from graspdiagram.learning.cpcvv import oneshot, voting

# k = 3 nets, 2 queries, 3 classes; entries are P(same).
P = np.array([
    [[0.9, 0.2, 0.6], [0.1, 0.7, 0.3]],
    [[0.8, 0.7, 0.1], [0.4, 0.6, 0.5]],
    [[0.2, 0.9, 0.1], [0.3, 0.3, 0.9]],
])


def test_soft_vote_is_weighted_mean_and_eq6():
    soft = voting.soft_same(P)
    np.testing.assert_allclose(soft[0], [1.9 / 3, 1.8 / 3, 0.8 / 3])
    np.testing.assert_allclose(voting.soft_different(P), 1 - soft)  # paper's P_c
    w = np.array([0.5, 0.25, 0.25])
    np.testing.assert_allclose(voting.soft_same(P, w)[1, 2], 0.5 * 0.3 + 0.25 * 0.5 + 0.25 * 0.9)


def test_eq5_decision_threshold_half():
    # 1 = different. Soft 'same' votes: [0.633, 0.6, 0.267] and [0.267, 0.533, 0.567].
    np.testing.assert_array_equal(voting.soft_decision(P), [[0, 0, 1], [1, 0, 0]])
    edge = np.full((2, 1), 0.5)
    assert voting.soft_decision(edge)[0] == 0  # exactly 1/2 "different" is not > 1/2


def test_eq7_argmin_of_different_is_argmax_of_same():
    c = voting.classify_soft(P)
    np.testing.assert_array_equal(c, np.argmin(voting.soft_different(P), axis=-1))
    np.testing.assert_array_equal(c, [0, 2])


def test_hard_vote_counts_majority_and_breaks_ties_by_soft():
    votes = voting.hard_votes(P)
    np.testing.assert_array_equal(votes, [[2, 2, 1], [0, 2, 1]])  # 0.5 is not a 'same' vote
    # Query 0: classes 0 and 1 both get 2 votes; class 0 has the higher soft vote.
    # Query 1: hard picks class 1 (2 votes), soft picks class 2 (0.567 > 0.533).
    np.testing.assert_array_equal(voting.classify_hard(P), [0, 1])
    np.testing.assert_array_equal(voting.hard_decision(P)[0], [0, 0, 1])


def test_soft_and_hard_can_disagree():
    # Two nets barely say same for class 0, one is sure about class 1.
    p = np.array([[[0.55, 0.45]], [[0.55, 0.45]], [[0.0, 1.0]]])
    assert voting.classify_hard(p)[0] == 0
    assert voting.classify_soft(p)[0] == 1


def test_episode_accuracies_from_fixed_matrix():
    labels = np.repeat(np.arange(4), 3)
    rnd = oneshot.make_round(labels, ways=3, rng=np.random.default_rng(0))
    assert len(rnd.queries) == 8 and rnd.episode_classes.shape == (8, 3)
    assert (rnd.episode_classes[np.arange(8), rnd.true_column] == rnd.query_class).all()
    # Net 0 always right, net 1 always wrong, net 2 right on the first half and on the
    # second half wrong in a third way.
    k, q, c = 3, 8, 3
    p = np.full((k, q, c), 0.1)
    rows = np.arange(q)
    p[0, rows, rnd.true_column] = 0.95
    wrong = (rnd.true_column + 1) % c
    other = (rnd.true_column + 2) % c
    p[1, rows, wrong] = 0.9
    p[2, rows[:4], rnd.true_column[:4]] = 0.8
    p[2, rows[4:], other[4:]] = 0.8
    acc = oneshot.accuracies(p, rnd.true_column)
    np.testing.assert_allclose(acc["accuracy_per_net"], [1.0, 0.0, 0.5])
    assert acc["accuracy_single"] == 0.5
    # Second half: true 0.95+0.1+0.1 beats 0.1+0.9+0.1 and 0.1+0.1+0.8; one vote each,
    # so hard voting falls back on the soft score.
    assert acc["accuracy_soft"] == 1.0
    assert acc["accuracy_hard"] == 1.0
    p[0, rows[4:], rnd.true_column[4:]] = 0.85  # now 1.05 < 1.1: soft goes wrong there
    assert oneshot.accuracies(p, rnd.true_column)["accuracy_soft"] == 0.5


def test_ties_do_not_favour_the_true_class():
    labels = np.repeat(np.arange(20), 2)
    rnd = oneshot.make_round(labels, ways=15, rng=np.random.default_rng(1))
    p = np.ones((2, len(rnd.queries), 15))  # saturated: every class ties
    acc = oneshot.accuracies(p, rnd.true_column)
    assert acc["accuracy_soft"] < 0.5
