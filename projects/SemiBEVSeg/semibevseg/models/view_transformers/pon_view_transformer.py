"""PON's dense-transformer pyramid (Roddick & Cipolla, CVPR 2020) behind the shared VT interface."""
import math
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import torch
import torch.nn.functional as F
from mmdet3d.registry import MODELS
from torch import nn

from ...structures import BEVGrid, bev_plane_points, field_of_view_mask, pixel_to_feature, project_to_image
from ..layers import ChannelsLastGroupNorm
from .base_view_transformer import BaseViewTransformer


@dataclass(frozen=True)
class DenseTransformerLayout:
    """Geometry of one pyramid level.

    Attributes:
        stride: Image pixels per feature column / row.
        z_min: Near edge of the level's depth band in metres.
        z_max: Far edge of the band.
        in_height: Feature rows cropped around the horizon band ``y in [y_min, y_max]``.
        out_depth: Depth bins of the polar output (``(z_max - z_min) / resolution``).
    """

    stride: int
    z_min: float
    z_max: float
    in_height: int
    out_depth: int


def pon_pyramid_layout(grid: BEVGrid, strides: Sequence[int], reference_focal_length: float,
                       y_range: Tuple[float, float]) -> List[DenseTransformerLayout]:
    """PON's assignment of depth bands to FPN levels, finest level first.

    Level ``i`` with focal ``f_i = f / stride_i`` (in feature pixels) sees ``z in [floor(f_i) res,
    floor(2 f_i) res]``: one feature row there spans about one grid cell. The finest level reaches out
    to ``grid.z_max`` and the coarsest one in to ``grid.z_min``; PON caps the finest band at ``z_max``,
    extending it instead only differs when ``2 f_0 res < z_max`` (small inputs), where PON would leave
    a gap. ``in_height = ceil(f_i (y_max - y_min) / z_min_i)`` rows hold the band ``y_range`` at the
    band's nearest depth.

    Args:
        grid: The view-transformer feature grid (its resolution is the depth-bin size).
        strides: FPN strides, finest first (PON: 8, 16, 32, 64, 128).
        reference_focal_length: Focal length in input pixels the layout is built for (PON: 630).
        y_range: ``(y_min, y_max)`` vertical extent in metres (camera y points down; PON: -2, 4).

    Returns:
        One :class:`DenseTransformerLayout` per level, finest (farthest) first.

    Raises:
        ValueError: if a band is empty or does not start and end on grid rows.
    """
    res = grid.resolution
    layouts = []
    for index, stride in enumerate(strides):
        focal = reference_focal_length / stride
        z_max = grid.z_max if index == 0 else math.floor(2 * focal) * res
        z_min = grid.z_min if index == len(strides) - 1 else math.floor(focal) * res
        z_max = min(z_max, grid.z_max)
        z_min = max(z_min, grid.z_min)
        rows = (z_max - z_min) / res
        start = (z_min - grid.z_min) / res
        if rows < 1 - 1e-6 or abs(rows - round(rows)) > 1e-6 or abs(start - round(start)) > 1e-6:
            raise ValueError(f'PON layout: level with stride {stride} gets depth band [{z_min}, {z_max}] m, which is '
                             f'not a non-empty whole number of {res} m rows of the grid starting at {grid.z_min} m; '
                             f'check reference_focal_length={reference_focal_length} and strides={list(strides)}')
        in_height = math.ceil(focal * (y_range[1] - y_range[0]) / z_min)
        layouts.append(
            DenseTransformerLayout(int(stride), float(z_min), float(z_max), int(in_height), int(round(rows))))
    return layouts


class DenseTransformer(nn.Module):
    """One pyramid level: crop a horizon band, collapse height into depth per column, resample.

    Args:
        layout: Geometry of this level.
        in_channels: FPN channels (256).
        channels: Channels of the BEV feature (64).
        x_centres: ``X`` lateral cell centres of the feature grid in metres.
        resolution: Depth-bin size in metres.
        y_mid: Height (camera y, metres) the crop is centred on.
        num_groups: GroupNorm groups after the 1x1 reduction (PON: 16).
    """

    def __init__(self,
                 layout: DenseTransformerLayout,
                 in_channels: int,
                 channels: int,
                 x_centres: torch.Tensor,
                 resolution: float,
                 y_mid: float,
                 num_groups: int = 16) -> None:
        super().__init__()
        self.layout = layout
        self.channels = channels
        self.y_mid = y_mid
        self.reduce = nn.Conv2d(in_channels, channels, 1)
        self.norm = ChannelsLastGroupNorm(channels, num_groups)
        # A 1x1 Conv1d over columns is one dense layer shared by all image columns.
        self.dense = nn.Conv1d(channels * layout.in_height, channels * layout.out_depth, 1)
        z_centres = layout.z_min + (torch.arange(layout.out_depth, dtype=torch.float64) + 0.5) * resolution
        self.register_buffer('x_centres', x_centres.to(torch.float64), persistent=False)
        self.register_buffer('z_centres', z_centres, persistent=False)
        self.register_buffer('cell_points', bev_plane_points(self.x_centres, z_centres[:, None]), persistent=False)

    def crop_rows(self, cam2img: torch.Tensor) -> torch.Tensor:
        """First cropped feature row per sample.

        The crop of ``in_height`` rows is centred on the feature row of the pixel ``v`` on which the point
        ``(0, y_mid, z_min)`` projects (:func:`project_to_image`; :func:`pixel_to_feature`: row ``i`` is
        computed at ``v = stride * i + 0.5``), rounded to the nearest row boundary.

        Args:
            cam2img: ``B x 3 x 3`` intrinsics of the network input.

        Returns:
            ``B`` int64 index of the top cropped row (may be negative or past the bottom: zero padding).
        """
        centre = cam2img.new_tensor([0.0, self.y_mid, self.layout.z_min], dtype=torch.float64)
        v_mid = pixel_to_feature(project_to_image(cam2img.double(), centre)[:, 1], self.layout.stride)
        return torch.floor(v_mid - self.layout.in_height / 2 + 0.5).long()

    def crop(self, feature: torch.Tensor, cam2img: torch.Tensor) -> torch.Tensor:
        """Crop (zero-padding where needed) ``in_height`` rows per sample, each with its own K.

        Args:
            feature: ``B x C x H x W`` FPN level.
            cam2img: ``B x 3 x 3``.

        Returns:
            ``B x C x in_height x W``.
        """
        batch, channels, height, width = feature.shape
        rows = self.crop_rows(cam2img).to(feature.device)[:, None] + torch.arange(
            self.layout.in_height, device=feature.device)  # B x h
        inside = (rows >= 0) & (rows < height)
        index = rows.clamp(0, height - 1).view(batch, 1, -1, 1).expand(batch, channels, -1, width)
        cropped = torch.gather(feature, 2, index)
        return cropped * inside.view(batch, 1, -1, 1).to(feature.dtype)

    def image_columns(self, cam2img: torch.Tensor) -> torch.Tensor:
        """Input pixel ``u = fx x / z + cx`` on which each BEV cell centre ``(x, 0, z)`` of this band projects.

        Args:
            cam2img: ``B x 3 x 3``.

        Returns:
            ``B x out_depth x X`` float64 continuous pixel coordinates.
        """
        return project_to_image(cam2img.double()[:, None, None], self.cell_points)[..., 0]

    def sampling_grid(self, cam2img: torch.Tensor, feature_width: int) -> torch.Tensor:
        """Normalised ``grid_sample`` locations of every BEV cell of this band in the polar feature.

        A cell centred at ``(x, z)`` samples image column ``u = fx x / z + cx`` (input pixels), i.e. the
        continuous feature column :func:`pixel_to_feature` ``(u, stride)`` (column ``j`` is computed at
        ``u = stride * j + 0.5``), and the depth bin whose centre is ``z``; ``align_corners=False``
        normalisation by the level's own width (``ceil(W / stride)`` columns, not ``W / stride``).

        Args:
            cam2img: ``B x 3 x 3``.
            feature_width: ``W_l`` columns of the polar feature.

        Returns:
            ``B x out_depth x X x 2`` (last dim: normalised column, normalised depth).
        """
        column = pixel_to_feature(self.image_columns(cam2img), self.layout.stride)  # B x D x X
        grid_u = 2 * column / feature_width - 1
        depth = (self.z_centres.view(1, -1, 1) - self.layout.z_min) / (self.layout.z_max - self.layout.z_min)
        grid_z = (2 * depth - 1).expand_as(grid_u)
        return torch.stack([grid_u, grid_z], dim=-1)

    def forward(self, feature: torch.Tensor, cam2img: torch.Tensor, img_width: int) -> torch.Tensor:
        """Lift one FPN level into its depth band.

        Args:
            feature: ``B x C_in x H x W``.
            cam2img: ``B x 3 x 3`` intrinsics of the network input.
            img_width: Width of the network input in pixels (before batch padding).

        Returns:
            ``B x channels x out_depth x X``.
        """
        cropped = self.crop(feature, cam2img)  # B x C_in x h x W
        reduced = F.relu(self.norm(self.reduce(cropped)))  # B x C x h x W
        batch, _, _, width = reduced.shape
        polar = self.dense(reduced.flatten(1, 2)).view(batch, self.channels, self.layout.out_depth, width)
        return self.resample(polar, cam2img, img_width)

    def resample(self, polar: torch.Tensor, cam2img: torch.Tensor, img_width: int) -> torch.Tensor:
        """Polar (depth bin x image column) feature -> Cartesian band of the BEV grid.

        Bilinear in the image column, exact in depth (cell centres are bin centres). Cells projecting
        outside the image (``u`` outside ``[0, W]``) get zeros; inside it, cells beyond the outermost
        computed column centres (``u < 0.5`` or past ``stride * (W_l - 1) + 0.5``) read that column, so
        the image's border columns are treated alike on both sides (zero padding there would darken
        up to ``stride - 1`` pixels at the right edge only, and break the flip).

        Args:
            polar: ``B x C x out_depth x W_l``.
            cam2img: ``B x 3 x 3``.
            img_width: Width ``W`` of the network input in pixels.

        Returns:
            ``B x C x out_depth x X``.
        """
        # Sample in at least float32: a half-precision grid would misplace columns by ~0.05 px.
        dtype = torch.promote_types(polar.dtype, torch.float32)
        grid = self.sampling_grid(cam2img, polar.shape[-1]).to(dtype)
        bev = F.grid_sample(polar.to(dtype), grid, mode='bilinear', padding_mode='border', align_corners=False)
        in_image = field_of_view_mask(cam2img.double()[:, None, None], self.cell_points, img_width).unsqueeze(1)
        return (bev * in_image.to(dtype)).to(polar.dtype)


@MODELS.register_module()
class PONViewTransformer(BaseViewTransformer):
    """The transformer pyramid of PON: one :class:`DenseTransformer` per FPN level, concatenated in depth.

    With the defaults (focal 630, strides 8..128, ``y in [-2, 4]`` m, 0.5 m bins) the bands are
    P3 39-50 m, P4 19.5-39, P5 9.5-19.5, P6 4.5-9.5, P7 1-4.5 (in_height 13, 13, 13, 14, 30).

    Args:
        in_channels: FPN channels.
        out_channels: BEV feature channels (64).
        strides: FPN strides, finest first; feature column ``j`` of a level is computed at input pixel
            ``u = stride * j + 0.5`` (:func:`~semibevseg.structures.pixel_to_feature`).
        reference_focal_length: Focal length (input pixels) the depth bands are designed for.
        y_range: Vertical extent ``(y_min, y_max)`` in metres in the camera frame (y down).
        num_groups: GroupNorm groups in each level.
        bev_grid: Label grid (dict or :class:`BEVGrid`).
        feature_resolution: Feature-grid cell size in metres (0.5 -> 98 x 100).
        init_cfg: mmengine initialisation config.
    """

    def __init__(self,
                 in_channels: int = 256,
                 out_channels: int = 64,
                 strides: Sequence[int] = (8, 16, 32, 64, 128),
                 reference_focal_length: float = 630.0,
                 y_range: Tuple[float, float] = (-2.0, 4.0),
                 num_groups: int = 16,
                 bev_grid: dict = dict(),
                 feature_resolution: float = 0.5,
                 init_cfg: Optional[dict] = None) -> None:
        super().__init__(
            bev_grid=bev_grid, feature_resolution=feature_resolution, out_channels=out_channels, init_cfg=init_cfg)
        self.layouts = pon_pyramid_layout(self.feature_grid, strides, reference_focal_length, y_range)
        x_centres = torch.as_tensor(self.feature_grid.x_centres())
        y_mid = (y_range[0] + y_range[1]) / 2
        self.levels = nn.ModuleList([
            DenseTransformer(layout, in_channels, out_channels, x_centres, self.feature_grid.resolution, y_mid,
                             num_groups) for layout in self.layouts
        ])

    def forward(self, features: Sequence[torch.Tensor], cam2img: torch.Tensor, img_shape: Tuple[int,
                                                                                                int]) -> torch.Tensor:
        """Lift FPN levels into the BEV plane.

        Args:
            features: ``len(strides)`` levels, finest first, each ``B x C x H_l x W_l``.
            cam2img: ``B x 3 x 3`` intrinsics of the network input (each sample its own).
            img_shape: ``(H, W)`` of the network input (before batch padding): cells projecting outside
                ``[0, W]`` are zero.

        Returns:
            ``B x out_channels x Z x X`` on :attr:`feature_grid`, row 0 nearest.
        """
        if len(features) != len(self.levels):
            raise ValueError(f'PONViewTransformer expects {len(self.levels)} feature levels (strides '
                             f'{[layout.stride for layout in self.layouts]}), got {len(features)}')
        cam2img = cam2img[:, :3, :3]
        bands = [level(feature, cam2img, img_shape[1]) for level, feature in zip(self.levels, features)]
        return torch.cat(bands[::-1], dim=-2)  # nearest (coarsest level) first
