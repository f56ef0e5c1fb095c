"""Where an ImageNet checkpoint comes from: a local file, an http(s) URL, or a ``torchvision://`` name.

torchvision is not part of the stack (and mmengine's ``torchvision://`` loader imports it), so the
published torchvision URLs of the ImageNet classifiers are listed here. Downloads go where torch caches
hub downloads (``torch.hub.get_dir()/checkpoints``, i.e. ``$TORCH_HOME/hub/checkpoints``), under the URL's
file name, through torch's own atomic download (a ``.partial`` file renamed only once complete and
verified). File names of the form ``name-<hex>.ext`` with eight or more hex digits carry the leading
digits of the file's SHA-256 (torchvision's convention); a downloaded, cached or local file whose hash
does not match is refused.
"""
import hashlib
import os
import os.path as osp
import re
import socket
from typing import Optional
from urllib.error import URLError
from urllib.parse import urlparse

import torch
from mmengine.dist import barrier, get_local_rank, get_world_size
from mmengine.logging import print_log

#: torchvision's ImageNet-1k weights (``IMAGENET1K_V1``, the ones ``pretrained=True`` gave PON and mmdet).
TORCHVISION_URLS = {
    'resnet18': 'https://download.pytorch.org/models/resnet18-f37072fd.pth',
    'resnet34': 'https://download.pytorch.org/models/resnet34-b627a593.pth',
    'resnet50': 'https://download.pytorch.org/models/resnet50-0676ba61.pth',
    'resnet101': 'https://download.pytorch.org/models/resnet101-63fe2227.pth',
    'resnet152': 'https://download.pytorch.org/models/resnet152-394f9c45.pth',
}
TORCHVISION_PREFIX = 'torchvision://'
# torch.hub's pattern, restricted to >= 8 hex digits so names such as 'model-best.pth' carry no hash.
HASH_REGEX = re.compile(r'-([a-f0-9]{8,})\.')
DOWNLOAD_TIMEOUT_S = 60.0


class PretrainedWeightsError(RuntimeError):
    """A checkpoint that cannot be found, fetched or trusted; the message names the URL or path."""


def hash_prefix_of(path_or_url: str) -> Optional[str]:
    """The SHA-256 prefix a torchvision-style file name carries (``resnet50-0676ba61.pth`` -> ``0676ba61``)."""
    match = HASH_REGEX.search(osp.basename(urlparse(path_or_url).path))
    return match.group(1) if match else None


def sha256_of(path: str, chunk_bytes: int = 1 << 20) -> str:
    """Hex SHA-256 of a file, read in chunks."""
    digest = hashlib.sha256()
    with open(path, 'rb') as handle:
        for chunk in iter(lambda: handle.read(chunk_bytes), b''):
            digest.update(chunk)
    return digest.hexdigest()


def verify_hash(path: str, source: Optional[str] = None) -> None:
    """Refuse ``path`` when its name carries a SHA-256 prefix that its content does not have.

    Args:
        path: Local file.
        source: The URL it came from, for the message.

    Raises:
        PretrainedWeightsError: on a mismatch.
    """
    expected = hash_prefix_of(path)
    if expected is None:
        return
    actual = sha256_of(path)
    if not actual.startswith(expected):
        origin = f' (from {source})' if source else ''
        raise PretrainedWeightsError(
            f'checkpoint {path}{origin} fails its hash check: the name says SHA-256 {expected}..., the content '
            f'is {actual}; delete the file and download it again (a truncated or altered copy)')


def cache_dir() -> str:
    """Where torch caches hub downloads: ``torch.hub.get_dir()/checkpoints``."""
    return osp.join(torch.hub.get_dir(), 'checkpoints')


def url_of(spec: str) -> Optional[str]:
    """The URL of a ``torchvision://name`` or http(s) spec; ``None`` for a local path.

    Raises:
        PretrainedWeightsError: for an unknown torchvision name.
    """
    if spec.startswith(TORCHVISION_PREFIX):
        name = spec[len(TORCHVISION_PREFIX):]
        if name not in TORCHVISION_URLS:
            raise PretrainedWeightsError(f'unknown torchvision checkpoint {spec!r}; known: ' +
                                         ', '.join(TORCHVISION_PREFIX + known for known in sorted(TORCHVISION_URLS)))
        return TORCHVISION_URLS[name]
    if spec.startswith(('http://', 'https://')):
        return spec
    return None


def cached_path_of(url: str, model_dir: Optional[str] = None) -> str:
    """The file a URL is cached as (``model_dir`` or :func:`cache_dir`, then the URL's file name)."""
    file_name = osp.basename(urlparse(url).path)
    if not file_name:
        raise PretrainedWeightsError(f'checkpoint URL {url!r} names no file')
    return osp.join(model_dir or cache_dir(), file_name)


def _download(url: str, path: str, progress: bool) -> None:
    """Download ``url`` to ``path`` atomically, verifying the name's hash before the file appears."""
    os.makedirs(osp.dirname(path), exist_ok=True)
    expected = hash_prefix_of(path)
    print_log(f'downloading {url} to {path}', logger='current')
    previous_timeout = socket.getdefaulttimeout()
    if previous_timeout is None:  # torch's urlopen has no timeout: a silent firewall would hang forever
        socket.setdefaulttimeout(DOWNLOAD_TIMEOUT_S)
    try:
        torch.hub.download_url_to_file(url, path, hash_prefix=expected, progress=progress)
    except RuntimeError as error:
        if 'invalid hash value' not in str(error):
            raise
        raise PretrainedWeightsError(
            f'checkpoint downloaded from {url} fails its hash check ({error}); nothing was written to '
            f'{path}') from error
    except (URLError, OSError, ValueError) as error:
        raise PretrainedWeightsError(
            f'cannot download the checkpoint {url} ({error}). Without network, fetch that URL on another '
            f'machine and place the file at {path} (the cache torch uses; set TORCH_HOME to move it), or '
            'give the local file path instead') from error
    finally:
        socket.setdefaulttimeout(previous_timeout)


def resolve_checkpoint(spec: str, model_dir: Optional[str] = None, progress: bool = False) -> str:
    """Local file of a checkpoint spec, downloading (once, on local rank 0 first) what is not cached.

    Args:
        spec: Local path, ``http(s)://.../name-<sha256 prefix>.pth`` or ``torchvision://resnet50``.
        model_dir: Cache folder for URLs; default :func:`cache_dir`.
        progress: Show a download progress bar.

    Returns:
        Path of a file whose hash (when its name carries one) has been verified.

    Raises:
        FileNotFoundError: a local path that does not exist.
        PretrainedWeightsError: an unknown torchvision name, a failed download (naming the URL and the path
            to place the file at) or a hash mismatch.
    """
    url = url_of(spec)
    if url is None:
        path = osp.expanduser(spec)
        if not osp.isfile(path):
            raise FileNotFoundError(f'checkpoint {spec!r} does not exist')
        verify_hash(path)
        return path
    path = cached_path_of(url, model_dir)
    world_size = get_world_size()
    error: Optional[Exception] = None
    if get_local_rank() == 0 and not osp.isfile(path):
        try:
            _download(url, path, progress)
        except PretrainedWeightsError as caught:
            error = caught
    if world_size > 1:
        barrier()  # the other ranks of the node read the file its rank 0 wrote (or report it missing)
    if error is not None:
        raise error
    if not osp.isfile(path):
        raise PretrainedWeightsError(f'checkpoint {url} is not at {path}; local rank 0 could not download it')
    verify_hash(path, source=url)
    return path
