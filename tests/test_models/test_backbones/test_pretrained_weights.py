"""ImageNet checkpoints from a file, an http(s) URL or a torchvision:// name: cached, hash-checked, clear failures.

A small checkpoint is served from a local HTTP server on 127.0.0.1; torch's hub cache is pointed at a
temporary TORCH_HOME so nothing outside the test's folder is read or written.
"""
import hashlib
import http.server
import os
import socket
import threading
from pathlib import Path
from typing import Dict, Iterator, List

import pytest
import torch
from mmdet.models.backbones import ResNet
from mmengine.registry import init_default_scope
from torch import nn

from projects.SemiBEVSeg.semibevseg.engine import load_config
from projects.SemiBEVSeg.semibevseg.models.backbones import (GroupNormResNet, PretrainedWeightsError,
                                                             pretrained_weights, resolve_checkpoint)

REPO_ROOT = Path(__file__).resolve().parents[3]
PAPER_CONFIG = REPO_ROOT / 'configs' / 'semibevseg' / 'semibevseg_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py'


class _Server:
    """A static file server on 127.0.0.1 that records the paths requested."""

    def __init__(self, root: Path) -> None:
        requests: List[str] = []

        class Handler(http.server.SimpleHTTPRequestHandler):

            def __init__(self, *args, **kwargs) -> None:
                super().__init__(*args, directory=str(root), **kwargs)

            def do_GET(self) -> None:  # noqa: N802 (http.server's name)
                requests.append(self.path)
                super().do_GET()

            def log_message(self, *args) -> None:
                pass

        self.requests = requests
        self.httpd = http.server.ThreadingHTTPServer(('127.0.0.1', 0), Handler)
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self.thread.start()

    def url(self, name: str) -> str:
        return f'http://127.0.0.1:{self.httpd.server_address[1]}/{name}'

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.fixture
def served(tmp_path: Path) -> Iterator[_Server]:
    (tmp_path / 'www').mkdir()
    server = _Server(tmp_path / 'www')
    yield server
    server.close()


@pytest.fixture
def torch_home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv('TORCH_HOME', str(tmp_path / 'torch_home'))
    monkeypatch.setattr(torch.hub, '_hub_dir', None)  # a set_dir() elsewhere would win over TORCH_HOME
    assert torch.hub.get_dir() == str(tmp_path / 'torch_home' / 'hub')
    return tmp_path / 'torch_home' / 'hub' / 'checkpoints'


def _publish(state: Dict[str, torch.Tensor], folder: Path, stem: str) -> str:
    """Save ``state`` as ``<stem>-<sha256[:8]>.pth`` in ``folder`` (torchvision's naming); returns the name."""
    tmp = folder / f'{stem}.tmp'
    torch.save(state, tmp)
    digest = hashlib.sha256(tmp.read_bytes()).hexdigest()
    name = f'{stem}-{digest[:8]}.pth'
    os.replace(tmp, folder / name)
    return name


def _bn_resnet18_state() -> Dict[str, torch.Tensor]:
    torch.manual_seed(0)
    reference = ResNet(depth=18)
    with torch.no_grad():
        for module in reference.modules():
            if isinstance(module, nn.BatchNorm2d):
                module.weight.uniform_(0.5, 1.5)
                module.bias.uniform_(-0.5, 0.5)
    return dict(reference.state_dict())


def _closed_port() -> int:
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def test_torchvision_names_map_to_the_published_imagenet_urls() -> None:
    assert pretrained_weights.url_of('torchvision://resnet50') == \
        'https://download.pytorch.org/models/resnet50-0676ba61.pth'
    assert pretrained_weights.url_of('torchvision://resnet18').endswith('/resnet18-f37072fd.pth')
    assert pretrained_weights.url_of('torchvision://resnet101').endswith('/resnet101-63fe2227.pth')
    assert pretrained_weights.url_of('checkpoints/resnet50.pth') is None
    with pytest.raises(PretrainedWeightsError, match=r"'torchvision://resnet49'.*torchvision://resnet50"):
        pretrained_weights.url_of('torchvision://resnet49')


def test_hash_prefix_needs_eight_hex_digits() -> None:
    assert pretrained_weights.hash_prefix_of('https://x/y/resnet50-0676ba61.pth') == '0676ba61'
    assert pretrained_weights.hash_prefix_of('/a/model-best.pth') is None  # 'be' is hex, but short
    assert pretrained_weights.hash_prefix_of('/a/iter_2000.pth') is None


def test_url_is_downloaded_once_into_torch_hub_cache(served: _Server, torch_home: Path, tmp_path: Path) -> None:
    name = _publish({'w': torch.arange(6.)}, tmp_path / 'www', 'tiny')
    path = resolve_checkpoint(served.url(name))
    assert path == str(torch_home / name)
    assert (torch_home / name).read_bytes() == (tmp_path / 'www' / name).read_bytes()
    assert resolve_checkpoint(served.url(name)) == path  # from the cache: no second request
    assert served.requests == [f'/{name}']
    assert sorted(p.name for p in torch_home.iterdir()) == [name]  # no .partial file left behind


def test_backbone_from_url_equals_backbone_from_file(served: _Server, torch_home: Path, tmp_path: Path) -> None:
    name = _publish(_bn_resnet18_state(), tmp_path / 'www', 'resnet18')
    from_url = GroupNormResNet(depth=18, bn_checkpoint=served.url(name))
    from_file = GroupNormResNet(depth=18, bn_checkpoint=str(tmp_path / 'www' / name))
    torch.manual_seed(1)
    from_url.init_weights()
    torch.manual_seed(2)
    from_file.init_weights()
    reference = _bn_resnet18_state()
    assert torch.equal(from_url.layer2[1].norm1.weight, reference['layer2.1.bn1.weight'])  # GN from BN affine
    for key, value in from_file.state_dict().items():
        assert torch.equal(from_url.state_dict()[key], value), key


def test_download_with_wrong_hash_is_refused_and_nothing_is_written(served: _Server, torch_home: Path,
                                                                    tmp_path: Path) -> None:
    torch.save({'w': torch.ones(3)}, tmp_path / 'www' / 'tiny-deadbeef.pth')  # the name claims another hash
    url = served.url('tiny-deadbeef.pth')
    with pytest.raises(PretrainedWeightsError, match=rf'{url}.*hash'):
        resolve_checkpoint(url)
    assert not torch_home.exists() or list(torch_home.iterdir()) == []


def test_cached_or_local_file_with_wrong_hash_is_refused(served: _Server, torch_home: Path, tmp_path: Path) -> None:
    torch_home.mkdir(parents=True)
    torch.save({'w': torch.ones(3)}, torch_home / 'tiny-0123abcd.pth')  # a corrupted copy in the cache
    with pytest.raises(PretrainedWeightsError, match='tiny-0123abcd.pth.*fails its hash check'):
        resolve_checkpoint(served.url('tiny-0123abcd.pth'))
    assert served.requests == []
    backbone = GroupNormResNet(depth=18, bn_checkpoint=str(torch_home / 'tiny-0123abcd.pth'))
    with pytest.raises(PretrainedWeightsError, match='fails its hash check'):
        backbone.init_weights()


def test_unreachable_url_names_the_url_and_where_to_put_the_file(torch_home: Path) -> None:
    url = f'http://127.0.0.1:{_closed_port()}/models/resnet50-0676ba61.pth'
    with pytest.raises(PretrainedWeightsError) as info:
        GroupNormResNet(depth=50, bn_checkpoint=url).init_weights()
    message = str(info.value)
    assert url in message and str(torch_home / 'resnet50-0676ba61.pth') in message
    assert not torch_home.exists() or list(torch_home.iterdir()) == []


def test_missing_local_file_still_names_the_path() -> None:
    with pytest.raises(FileNotFoundError, match='checkpoints/not_here.pth.*torchvision://resnet18'):
        GroupNormResNet(depth=18, bn_checkpoint='checkpoints/not_here.pth').init_weights()


def test_paper_r50_config_initialises_its_groupnorm_backbone_from_a_local_url(served: _Server, torch_home: Path,
                                                                              tmp_path: Path,
                                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    cfg = load_config(str(PAPER_CONFIG))
    assert cfg.model.segmentor.backbone.bn_checkpoint == 'torchvision://resnet50'
    # A few tensors of torchvision's ResNet-50 (BatchNorm) layout: enough to see each kind of copy.
    shapes = {
        'conv1.weight': (64, 3, 7, 7),
        'bn1.weight': (64, ),
        'bn1.running_mean': (64, ),
        'layer1.0.bn1.weight': (64, ),
        'layer1.0.bn1.bias': (64, ),
        'layer4.2.bn3.weight': (2048, ),
        'layer3.0.downsample.1.bias': (1024, ),
        'layer2.1.conv2.weight': (128, 128, 3, 3),
        'fc.weight': (1000, 2048)
    }
    generator = torch.Generator().manual_seed(0)
    state = {key: torch.rand(shape, generator=generator) + 0.5 for key, shape in shapes.items()}
    name = _publish(state, tmp_path / 'www', 'resnet50')
    monkeypatch.setitem(pretrained_weights.TORCHVISION_URLS, 'resnet50', served.url(name))

    init_default_scope(cfg.default_scope)
    from mmdet3d.registry import MODELS
    backbone = MODELS.build(cfg.model.segmentor.backbone)
    backbone.init_weights()
    assert served.requests == [f'/{name}'] and (torch_home / name).is_file()
    assert isinstance(backbone.norm1, nn.BatchNorm2d) and isinstance(backbone.layer1[0].norm1, nn.GroupNorm)
    assert torch.equal(backbone.conv1.weight, state['conv1.weight'])
    assert torch.equal(backbone.norm1.running_mean, state['bn1.running_mean'])  # the BN stem, statistics too
    assert torch.equal(backbone.layer1[0].norm1.weight, state['layer1.0.bn1.weight'])  # BN affine -> GN
    assert torch.equal(backbone.layer1[0].norm1.bias, state['layer1.0.bn1.bias'])
    assert torch.equal(backbone.layer4[2].norm3.weight, state['layer4.2.bn3.weight'])
    assert torch.equal(backbone.layer3[0].downsample[1].bias, state['layer3.0.downsample.1.bias'])
    assert torch.equal(backbone.layer2[1].conv2.weight, state['layer2.1.conv2.weight'])
