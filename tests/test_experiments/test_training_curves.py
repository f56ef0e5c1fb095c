"""experiments.training_curves (behind analyze_logs.py and the reports): curves that compare methods on the
same footing."""
import math

from projects.SemiBEVSeg.semibevseg.experiments import training_curves

SUP_ONLY = dict(iter=10, loss=1.1, loss_dice=1.0, loss_bce=0.1)
SEMI = dict(
    iter=10, loss=1.2, sup_loss_dice=1.0, sup_loss_bce=0.1, loss_seg_consistency=0.05, loss_feature_consistency=0.05)
CPS = dict(
    iter=10,
    loss=2.4,
    sup_1_loss_dice=1.0,
    sup_1_loss_bce=0.1,
    sup_2_loss_dice=0.9,
    sup_2_loss_bce=0.2,
    loss_cps_1=0.05,
    loss_cps_2=0.05)
UNIMATCH = dict(
    iter=10,
    loss=1.3,
    sup_loss_dice=1.0,
    loss_strong_view_1=0.1,
    loss_strong_view_2=0.1,
    loss_feature_perturbation=0.1,
    confident_ratio=0.8)


def test_supervised_loss_is_one_network_labeled_loss() -> None:
    assert math.isclose(training_curves.supervised_loss(SUP_ONLY), 1.1)
    assert math.isclose(training_curves.supervised_loss(SEMI), 1.1)  # the unlabeled terms are not in it
    assert math.isclose(training_curves.supervised_loss(CPS), 1.1)  # mean of the two networks, not their sum
    assert math.isnan(training_curves.supervised_loss(dict(iter=1)))


def test_unlabeled_terms_of_every_method_and_none_of_sup_only() -> None:
    assert training_curves.unlabeled_loss_keys([SUP_ONLY]) == []
    assert training_curves.unlabeled_loss_keys([SEMI]) == ['loss_feature_consistency', 'loss_seg_consistency']
    assert training_curves.unlabeled_loss_keys([CPS]) == ['loss_cps_1', 'loss_cps_2']
    assert training_curves.unlabeled_loss_keys(
        [UNIMATCH]) == ['loss_feature_perturbation', 'loss_strong_view_1', 'loss_strong_view_2']
