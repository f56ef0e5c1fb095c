"""TwoNetworkSegmentor: predict_on picks the predicting network, bad names are refused, checkpoints warm-start."""
from typing import Dict, List, Optional, Tuple

import pytest
import torch
from mmdet3d.registry import MODELS
from mmdet3d.utils import register_all_modules
from test_semi_bev_segmentor import semi_cfg, tiny_segmentor_cfg
from torch import nn

import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the components)
from projects.SemiBEVSeg.semibevseg.models.segmentors import TwoNetworkSegmentor


class TaggedNetwork(nn.Linear):
    """A stand-in for a ``BEVSegmentor``: weights to load, and a forward that says who ran in which mode."""

    def __init__(self, tag: str) -> None:
        super().__init__(2, 2)
        self.tag = tag

    def forward(self, inputs: dict, data_samples: Optional[list] = None, mode: str = 'tensor') -> Tuple[str, str]:
        return self.tag, mode


class NetworkPair(TwoNetworkSegmentor):
    network_names = ('first', 'second')

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.first = TaggedNetwork('first')
        self.second = TaggedNetwork('second')

    def loss(self, inputs: dict, data_samples: List) -> Dict[str, torch.Tensor]:
        return dict(loss=torch.zeros(()))


def single_network_state() -> Dict[str, torch.Tensor]:
    return dict(weight=torch.arange(4.0).reshape(2, 2), bias=torch.tensor([5.0, 6.0]))


def test_predict_and_tensor_run_on_predict_on_the_first_network_by_default() -> None:
    pair = NetworkPair()
    assert pair.semi_test_cfg == dict(predict_on='first') and pair.semi_train_cfg == dict(sup_weight=1.0)
    assert pair(dict(), mode='predict') == ('first', 'predict')
    assert pair(dict(), mode='tensor') == ('first', 'tensor')
    assert NetworkPair(semi_test_cfg=dict(predict_on='second'))(dict(), mode='tensor') == ('second', 'tensor')
    assert set(pair(dict(), [], mode='loss')) == {'loss'}
    with pytest.raises(ValueError, match="NetworkPair: invalid mode 'train'"):
        pair(dict(), mode='train')
    with pytest.raises(ValueError, match="NetworkPair: network must be 'first' or 'second', got 'third'"):
        pair.network('third')


@pytest.mark.parametrize('segmentor, names', [('SemiBEVSegmentor', ('teacher', 'student')),
                                              ('CPSSegmentor', ('network_1', 'network_2'))])
def test_a_wrong_predict_on_names_the_model_and_its_networks(segmentor: str, names: Tuple[str, str]) -> None:
    register_all_modules(init_default_scope=True)
    cfg = dict(
        type=segmentor,
        segmentor=tiny_segmentor_cfg(),
        data_preprocessor=semi_cfg()['data_preprocessor'],
        semi_test_cfg=dict(predict_on='ema'))
    message = f"{segmentor}: semi_test_cfg.predict_on must be '{names[0]}' or '{names[1]}', got 'ema'"
    with pytest.raises(ValueError, match=message):
        MODELS.build(cfg)


def test_a_single_network_checkpoint_warm_starts_both_networks() -> None:
    pair = NetworkPair()
    pair.load_state_dict(single_network_state(), strict=True)
    for network in (pair.first, pair.second):
        torch.testing.assert_close(network.weight, single_network_state()['weight'])
        torch.testing.assert_close(network.bias, single_network_state()['bias'])
    # Nested in another module, the keys under the pair's prefix are the ones copied.
    holder = nn.ModuleDict(dict(model=NetworkPair()))
    holder.load_state_dict({f'model.{key}': value for key, value in single_network_state().items()}, strict=True)
    torch.testing.assert_close(holder['model'].second.bias, single_network_state()['bias'])


def test_a_checkpoint_of_the_pair_loads_as_it_is() -> None:
    pair = NetworkPair()
    with torch.no_grad():
        pair.second.bias.fill_(7.0)
    reloaded = NetworkPair()
    reloaded.load_state_dict(pair.state_dict(), strict=True)
    torch.testing.assert_close(reloaded.second.bias, torch.full((2, ), 7.0))
    torch.testing.assert_close(reloaded.first.weight, pair.first.weight)
    # A pair checkpoint missing one network is reported, not filled from the other.
    partial = {key: value for key, value in pair.state_dict().items() if key.startswith('first.')}
    with pytest.raises(RuntimeError, match='second.weight'):
        reloaded.load_state_dict(partial, strict=True)
