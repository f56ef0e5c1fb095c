"""One BEVFormer encoder layer without temporal input: BEV self-attention, image cross-attention, FFN."""
import torch
from mmcv.cnn.bricks.transformer import FFN
from mmcv.ops import MultiScaleDeformableAttention
from mmengine.model import BaseModule
from torch import nn

from .pillar_cross_attention import PillarCrossAttention


class BEVFormerEncoderLayer(BaseModule):
    """Post-norm layer ``self_attn -> norm -> cross_attn -> norm -> ffn -> norm`` as in BEVFormer.

    BEV self-attention is deformable attention over the query grid itself (one level, reference point
    at each query's own cell): BEVFormer's temporal self-attention with no history reduces to exactly
    this. It costs ``O(N * num_points)``; plain attention would build an ``N x N`` matrix per head
    (98 x 100 queries: 96 M entries), out of reach for CPU training.

    Args:
        embed_dims: Channels ``C``.
        num_heads: Heads of both attentions.
        num_levels: FPN levels for the cross-attention.
        self_attn_points: Sampling points per head of the self-attention.
        cross_attn_points: Sampling points per head, level and pillar point of the cross-attention.
        num_pillar_points: Pillar points ``D`` per query.
        feedforward_channels: Hidden width of the FFN.
        dropout: Dropout in both attentions and the FFN.
        init_cfg: mmengine initialisation config.
    """

    def __init__(self,
                 embed_dims: int,
                 num_heads: int,
                 num_levels: int,
                 self_attn_points: int,
                 cross_attn_points: int,
                 num_pillar_points: int,
                 feedforward_channels: int,
                 dropout: float = 0.1,
                 init_cfg: dict = None) -> None:
        super().__init__(init_cfg=init_cfg)
        self.self_attention = MultiScaleDeformableAttention(
            embed_dims=embed_dims,
            num_heads=num_heads,
            num_levels=1,
            num_points=self_attn_points,
            dropout=dropout,
            batch_first=True)
        self.cross_attention = PillarCrossAttention(
            embed_dims=embed_dims,
            num_heads=num_heads,
            num_levels=num_levels,
            num_points=cross_attn_points,
            num_pillar_points=num_pillar_points,
            dropout=dropout)
        self.ffn = FFN(embed_dims=embed_dims, feedforward_channels=feedforward_channels, ffn_drop=dropout)
        self.norms = nn.ModuleList(nn.LayerNorm(embed_dims) for _ in range(3))

    def forward(self, query: torch.Tensor, query_pos: torch.Tensor, self_reference_points: torch.Tensor,
                query_shape: torch.Tensor, value: torch.Tensor, reference_points: torch.Tensor, visible: torch.Tensor,
                spatial_shapes: torch.Tensor, level_start_index: torch.Tensor) -> torch.Tensor:
        """Refine the BEV queries once.

        Args:
            query: ``B x N x C`` BEV queries, row-major over the ``Z_q x X_q`` query grid.
            query_pos: ``B x N x C`` positional encoding.
            self_reference_points: ``B x N x 1 x 2`` normalised own-cell centres.
            query_shape: ``1 x 2`` long tensor ``(Z_q, X_q)``.
            value: ``B x S x C`` flattened image features.
            reference_points: ``B x N x D x L x 2`` normalised per-level locations of the pillar points.
            visible: ``B x N x D`` visibility of the pillar points.
            spatial_shapes: ``L x 2`` long tensor of FPN ``(H_l, W_l)``.
            level_start_index: ``L`` long tensor of level offsets in ``S``.

        Returns:
            ``B x N x C`` refined queries.
        """
        query = self.norms[0](
            self.self_attention(
                query=query,
                query_pos=query_pos,
                reference_points=self_reference_points,
                spatial_shapes=query_shape,
                level_start_index=query_shape.new_zeros(1)))
        query = self.norms[1](
            self.cross_attention(query, query_pos, value, reference_points, visible, spatial_shapes, level_start_index))
        return self.norms[2](self.ffn(query))
