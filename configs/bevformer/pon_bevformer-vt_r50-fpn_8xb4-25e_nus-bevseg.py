# PON's backbone, neck, decoder and head with a BEVFormer-style 3D-to-2D view transformer in place of the
# dense-transformer pyramid, fully supervised (100 %). Learned queries on the 0.5 m grid (98 x 100), a
# pillar of 4 camera-frame points per query (y = -1.25 .. 3.25 m, slab centres of PON's [-2, 4] m),
# deformable spatial cross-attention over P3-P7, deformable BEV self-attention, 3 encoder layers.
_base_ = ['../pon/pon_r50-fpn_8xb4-25e_nus-bevseg.py']

model = dict(
    view_transformer=dict(
        _delete_=True,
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
        out_channels=64))
