"""Spatial cross-attention from BEV queries to multi-scale image features through pillar points."""
import torch
from mmcv.ops import MultiScaleDeformableAttention
from mmengine.model import BaseModule
from torch import nn


class PillarCrossAttention(BaseModule):
    """BEVFormer's spatial cross-attention for one camera, on ``mmcv.ops.MultiScaleDeformableAttention``.

    Every visible (query, pillar point) pair becomes one deformable-attention query whose reference
    points are the pillar point's pixel on each FPN level; it samples ``num_points`` learned offsets
    around it per head and level. A query's update is the mean over its visible pillar points (as
    BEVFormer averages over the cameras that see a query); queries no point of which is visible
    keep their input. Only visible pairs are sampled: in a front camera's frustum that is about half
    of them, which halves time and memory. Unlike BEVFormer's own kernel, the softmax over sampling
    points runs per pillar point rather than over the whole pillar; this lets the stock mmcv module
    (with its CUDA kernel and CPU path) do the sampling.

    Args:
        embed_dims: Query and value channels ``C``.
        num_heads: Attention heads.
        num_levels: FPN levels ``L`` in the value.
        num_points: Sampling points per head, level and pillar point.
        num_pillar_points: Pillar points ``D`` per query; each gets a learned embedding so the points
            of one pillar can choose different offsets.
        dropout: Dropout on the aggregated update before the residual.
        init_cfg: mmengine initialisation config.
    """

    def __init__(self,
                 embed_dims: int,
                 num_heads: int,
                 num_levels: int,
                 num_points: int,
                 num_pillar_points: int,
                 dropout: float = 0.1,
                 init_cfg: dict = None) -> None:
        super().__init__(init_cfg=init_cfg)
        self.deformable_attention = MultiScaleDeformableAttention(
            embed_dims=embed_dims,
            num_heads=num_heads,
            num_levels=num_levels,
            num_points=num_points,
            dropout=0.0,
            batch_first=True)
        self.pillar_point_embed = nn.Parameter(torch.empty(num_pillar_points, embed_dims))
        nn.init.normal_(self.pillar_point_embed)
        self.dropout = nn.Dropout(dropout)
        self.num_levels = num_levels

    def forward(self, query: torch.Tensor, query_pos: torch.Tensor, value: torch.Tensor, reference_points: torch.Tensor,
                visible: torch.Tensor, spatial_shapes: torch.Tensor, level_start_index: torch.Tensor) -> torch.Tensor:
        """Update the BEV queries from the image.

        Args:
            query: ``B x N x C`` BEV queries.
            query_pos: ``B x N x C`` positional encoding of the queries.
            value: ``B x S x C`` image features of all levels, flattened and concatenated.
            reference_points: ``B x N x D x L x 2`` pillar points' normalised locations on each level
                (see :func:`level_reference_points`).
            visible: ``B x N x D`` mask of pillar points the camera sees.
            spatial_shapes: ``L x 2`` long tensor of ``(H_l, W_l)``.
            level_start_index: ``L`` long tensor, start of each level in ``S``.

        Returns:
            ``B x N x C`` updated queries (residual included).
        """
        batch_size, num_queries, num_pillar_points = visible.shape
        embed_dims = query.shape[-1]
        flat_visible = visible.reshape(batch_size, -1)  # B x N*D
        # Rebatch: visible pairs first (stable, so in query order), padded to the largest count.
        max_visible = max(int(flat_visible.sum(dim=1).max()), 1)
        order = torch.argsort(flat_visible.to(torch.uint8), dim=1, descending=True, stable=True)
        order = order[:, :max_visible]  # B x M indices into N*D
        keep = torch.gather(flat_visible, 1, order)  # B x M, False on padding
        query_index = order // num_pillar_points
        point_index = order % num_pillar_points

        gather_index = query_index.unsqueeze(-1).expand(-1, -1, embed_dims)
        pair_query = torch.gather(query + query_pos, 1, gather_index) + self.pillar_point_embed[point_index]
        pair_reference = torch.gather(
            reference_points.reshape(batch_size, -1, self.num_levels * 2), 1,
            order.unsqueeze(-1).expand(-1, -1, self.num_levels * 2))
        pair_reference = pair_reference.view(batch_size, -1, self.num_levels, 2)  # B x M x L x 2
        # A zero identity makes the mmcv module return only the attention output (no residual).
        pair_update = self.deformable_attention(
            query=pair_query,
            value=value,
            identity=query.new_zeros(()),
            reference_points=pair_reference,
            spatial_shapes=spatial_shapes,
            level_start_index=level_start_index)  # B x M x C
        pair_update = pair_update * keep.unsqueeze(-1).to(pair_update.dtype)

        update = pair_update.new_zeros(batch_size, num_queries, embed_dims)
        update = update.scatter_add(1, gather_index, pair_update)  # B x N x C: sum over visible points
        num_visible = visible.sum(dim=-1, keepdim=True).clamp(min=1).to(update.dtype)  # B x N x 1
        return query + self.dropout(update / num_visible)
