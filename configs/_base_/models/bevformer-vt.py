# A BEVFormer-style 3D-to-2D view transformer (single frame, one camera) for the PON-style segmentor,
# swapped in by a child config with
#     model = dict(view_transformer=dict(_base_.bevformer_view_transformer, _delete_=True))
# (semi-supervised configs: model.segmentor.view_transformer). Learned queries on the 0.5 m grid
# (98 x 100) with a learned row/column encoding; a pillar of 4 camera-frame points per query at
# y = -1.25 .. 3.25 m (slab centres of PON's [-2, 4] m) projected with the sample's K; deformable
# spatial cross-attention over FPN P3-P7, deformable BEV self-attention, 3 post-norm encoder layers,
# a linear projection to the 64-channel BEV feature.
bevformer_view_transformer = dict(
    type='BEVFormerViewTransformer',
    in_channels=256,
    num_levels=5,
    embed_dims=128,
    num_heads=4,
    num_layers=3,
    query_resolution=0.5,
    pillar_heights=(-1.25, 0.25, 1.75, 3.25),
    self_attn_points=4,
    cross_attn_points=2,
    feedforward_channels=256,
    dropout=0.1,
    bev_grid=dict(x_min=-25.0, x_max=25.0, z_min=1.0, z_max=50.0, resolution=0.25),
    feature_resolution=0.5,
    out_channels=64)

# For the CPU-sized synthetic-world models (ResNet-18, 128-channel FPN, 400 x 300 input): 1 m queries
# (49 x 50, bilinearly upsampled, centre-aligned, to the 98 x 100 feature grid), 64 channels, two layers.
bevformer_view_transformer_cpu = dict(
    bevformer_view_transformer,
    in_channels=128,
    embed_dims=64,
    num_layers=2,
    query_resolution=1.0,
    feedforward_channels=128)
