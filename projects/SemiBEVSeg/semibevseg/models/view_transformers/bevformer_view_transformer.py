"""BEVFormer-style 3D-to-2D view transformer: BEV queries look up the image through pillar points."""
import math
from typing import Optional, Sequence, Tuple

import torch
import torch.nn.functional as F
from mmdet3d.registry import MODELS
from torch import nn
from torch.utils.checkpoint import checkpoint

from .base_view_transformer import BaseViewTransformer
from .bevformer_layers import (BEVFormerEncoderLayer, bev_self_reference_points, level_reference_points, pillar_points,
                               project_pillar_points)


@MODELS.register_module()
class BEVFormerViewTransformer(BaseViewTransformer):
    """Single-frame, single-camera BEVFormer encoder in place of PON's dense transformer.

    Learned queries on a query grid with the shared grid's extents (by default the 0.5 m feature
    grid; a coarser one is bilinearly upsampled, centre-aligned, to the feature grid) carry a
    positional encoding. Each query owns a pillar of camera-frame points ``(x, y_k, z)`` at its cell
    centre; projected with the sample's K and placed on each level where its column was computed
    (``u = stride * j + 0.5``) they are the reference points of :class:`PillarCrossAttention`
    (deformable attention over all FPN levels; points behind the camera or outside the image masked).
    Each encoder layer is deformable BEV self-attention, cross-attention and an FFN
    (:class:`BEVFormerEncoderLayer`); a linear projection gives the ``out_channels`` BEV feature the
    decoder and the feature-consistency loss read.

    Args:
        in_channels: Channels of every FPN level.
        num_levels: Number of FPN levels given to :meth:`forward`.
        strides: Input pixels per feature column of each level, finest first; ``None`` is FPN's
            ``8, 16, 32, ...`` (P3 onwards) for ``num_levels`` levels.
        embed_dims: Query channels ``C`` (even, for the learned row/column encoding).
        num_heads: Attention heads.
        num_layers: Encoder layers.
        query_resolution: Query cell size in metres; ``None`` uses ``feature_resolution``.
        pillar_heights: Camera-frame ``y`` of the pillar points in metres (y down). The default is the
            centres of four equal slabs of PON's ``[-2, 4]`` m range.
        self_attn_points: Sampling points per head of the BEV self-attention.
        cross_attn_points: Sampling points per head, level and pillar point of the cross-attention.
        feedforward_channels: Hidden width of the FFNs.
        dropout: Dropout in attentions and FFNs.
        positional_encoding: Config of a positional encoding taking a ``1 x Z_q x X_q`` mask and
            returning ``1 x C x Z_q x X_q``; ``None`` builds ``mmdet.LearnedPositionalEncoding`` for
            the query grid.
        with_cp: Recompute each encoder layer in the backward pass (gradient checkpointing) instead of
            keeping its activations: less memory, about one more forward pass of time.
        bev_grid: Label grid, see :class:`BaseViewTransformer`.
        feature_resolution: Output cell size (0.5 m -> 98 x 100).
        out_channels: Output channels (64).
        init_cfg: mmengine initialisation config.
    """

    def __init__(self,
                 in_channels: int = 256,
                 num_levels: int = 5,
                 strides: Optional[Sequence[int]] = None,
                 embed_dims: int = 128,
                 num_heads: int = 4,
                 num_layers: int = 3,
                 query_resolution: Optional[float] = None,
                 pillar_heights: Sequence[float] = (-1.25, 0.25, 1.75, 3.25),
                 self_attn_points: int = 4,
                 cross_attn_points: int = 2,
                 feedforward_channels: int = 256,
                 dropout: float = 0.1,
                 positional_encoding: Optional[dict] = None,
                 with_cp: bool = False,
                 bev_grid: dict = dict(),
                 feature_resolution: float = 0.5,
                 out_channels: int = 64,
                 init_cfg: dict = None) -> None:
        super().__init__(
            bev_grid=bev_grid, feature_resolution=feature_resolution, out_channels=out_channels, init_cfg=init_cfg)
        if embed_dims % 2 or embed_dims % num_heads:
            raise ValueError(f'embed_dims must be even and divisible by num_heads={num_heads}, '
                             f'got {embed_dims}')
        if len(pillar_heights) == 0 or num_layers < 1 or num_levels < 1:
            raise ValueError(f'need at least one pillar height, layer and level, got pillar_heights='
                             f'{pillar_heights}, num_layers={num_layers}, num_levels={num_levels}')
        strides = tuple(8 * 2**level for level in range(num_levels)) if strides is None else tuple(strides)
        if len(strides) != num_levels:
            raise ValueError(f'strides={list(strides)} must give one stride per level (num_levels={num_levels})')
        self.query_grid = self.bev_grid.with_resolution(feature_resolution if query_resolution is
                                                        None else query_resolution)
        self.in_channels = in_channels
        self.num_levels = num_levels
        self.strides = strides
        self.embed_dims = embed_dims
        self.with_cp = with_cp
        num_rows, num_cols = self.query_grid.shape

        self.bev_queries = nn.Embedding(num_rows * num_cols, embed_dims)
        if positional_encoding is None:
            positional_encoding = dict(
                type='mmdet.LearnedPositionalEncoding',
                num_feats=embed_dims // 2,
                row_num_embed=num_rows,
                col_num_embed=num_cols)
        self.positional_encoding = MODELS.build(positional_encoding)
        self.input_projection = nn.Linear(in_channels, embed_dims)
        self.level_embed = nn.Parameter(torch.empty(num_levels, embed_dims))
        nn.init.normal_(self.level_embed)
        self.layers = nn.ModuleList(
            BEVFormerEncoderLayer(
                embed_dims=embed_dims,
                num_heads=num_heads,
                num_levels=num_levels,
                self_attn_points=self_attn_points,
                cross_attn_points=cross_attn_points,
                num_pillar_points=len(pillar_heights),
                feedforward_channels=feedforward_channels,
                dropout=dropout) for _ in range(num_layers))
        self.output_projection = nn.Linear(embed_dims, out_channels)

        self.register_buffer('pillar_points', pillar_points(self.query_grid, pillar_heights), persistent=False)
        self.register_buffer('self_reference_points', bev_self_reference_points(self.query_grid), persistent=False)
        self.register_buffer('query_shape', torch.tensor([[num_rows, num_cols]]), persistent=False)

    def reference_points(self, cam2img: torch.Tensor, img_shape: Tuple[int, int],
                         spatial_shapes: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        """Per-level locations and visibility of every query's pillar points.

        Args:
            cam2img: ``B x 3 x 3`` intrinsics of the network input.
            img_shape: ``(H, W)`` of the network input.
            spatial_shapes: ``L x 2`` long tensor of the levels' ``(H_l, W_l)``.

        Returns:
            ``(reference_points, visible)``: ``B x N x D x L x 2`` normalised locations for mmcv's
            deformable attention and the ``B x N x D`` visibility mask.

        Raises:
            ValueError: if a level is smaller than ``ceil(img_shape / stride)``, i.e. ``strides`` do not
                describe the features.
        """
        for (height, width), stride in zip(spatial_shapes.tolist(), self.strides):
            if height < math.ceil(img_shape[0] / stride) or width < math.ceil(img_shape[1] / stride):
                raise ValueError(f'a {height} x {width} level cannot have stride {stride} on a '
                                 f'{img_shape[0]} x {img_shape[1]} input; check strides={list(self.strides)}')
        pixels, visible = project_pillar_points(self.pillar_points, cam2img, img_shape)
        return level_reference_points(pixels, spatial_shapes, self.strides), visible

    def _flatten_features(self, features: Sequence[torch.Tensor]) -> Tuple[torch.Tensor, torch.Tensor]:
        """FPN levels -> value ``B x S x C`` (projected, level-embedded) and ``L x 2`` shapes."""
        if len(features) != self.num_levels:
            raise ValueError(f'{type(self).__name__} was built for num_levels={self.num_levels} FPN levels, '
                             f'got {len(features)}')
        values, shapes = [], []
        for level, feature in enumerate(features):
            if feature.dim() != 4 or feature.shape[1] != self.in_channels:
                raise ValueError(f'FPN level {level} must be B x {self.in_channels} x H x W, '
                                 f'got {tuple(feature.shape)}')
            values.append(self.input_projection(feature.flatten(2).transpose(1, 2)) + self.level_embed[level])
            shapes.append(feature.shape[-2:])
        return torch.cat(values, dim=1), torch.as_tensor(shapes, dtype=torch.long, device=values[0].device)

    def forward(self, features: Sequence[torch.Tensor], cam2img: torch.Tensor, img_shape: Tuple[int,
                                                                                                int]) -> torch.Tensor:
        """Lift FPN features into the BEV plane.

        Args:
            features: FPN levels, finest first, each ``B x in_channels x H_l x W_l``.
            cam2img: ``B x 3 x 3`` intrinsics of the network input.
            img_shape: ``(H, W)`` of the network input.

        Returns:
            ``B x out_channels x Z x X`` BEV feature on :attr:`feature_grid`.
        """
        value, spatial_shapes = self._flatten_features(features)
        batch_size = value.shape[0]
        reference_points, visible = self.reference_points(cam2img, img_shape, spatial_shapes)  # checks cam2img
        if cam2img.shape[0] != batch_size:
            raise ValueError(f'cam2img has {cam2img.shape[0]} matrices for a batch of {batch_size}')
        level_start_index = torch.cat([spatial_shapes.new_zeros(1), spatial_shapes.prod(1).cumsum(0)[:-1]])

        num_rows, num_cols = self.query_grid.shape
        query = self.bev_queries.weight.unsqueeze(0).expand(batch_size, -1, -1)  # B x N x C
        query_mask = query.new_zeros((1, num_rows, num_cols))
        query_pos = self.positional_encoding(query_mask).flatten(2).transpose(1, 2).expand(batch_size, -1, -1)
        self_reference_points = self.self_reference_points[None, :, None].expand(batch_size, -1, -1, -1)
        layer_inputs = (query_pos, self_reference_points, self.query_shape, value, reference_points, visible,
                        spatial_shapes, level_start_index)
        for layer in self.layers:
            if self.with_cp and self.training and torch.is_grad_enabled():
                query = checkpoint(layer, query, *layer_inputs, use_reentrant=False)
            else:
                query = layer(query, *layer_inputs)

        bev = self.output_projection(query).transpose(1, 2).reshape(batch_size, -1, num_rows, num_cols)
        if (num_rows, num_cols) != self.feature_shape:
            # Both grids share their extents, so align_corners=False maps cell centre to cell centre.
            bev = F.interpolate(bev, size=self.feature_shape, mode='bilinear', align_corners=False)
        return bev  # B x out_channels x Z x X
