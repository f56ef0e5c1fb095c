# Diagnostic of the protocol: the validation scenes of the parent, every image yawed by conjoint rotation as
# sup-only-cr trains (|alpha| <= 35 deg, replicate border, before the resize) but with probability 1, labels
# and validity rotated with it. The angles come from the run's seed (randomness.seed), so every checkpoint
# tested with the same seed and loader workers meets the same rotated images.
_base_ = ['./pon_r18-fpn_protocol_val-scenes-synthetic-3way.py']

test_pipeline = [
    dict(type='LoadBEVImage'),
    dict(type='LoadBEVLabel', bev_grid=_base_.bev_grid),
    dict(type='ConjointRotation', alpha_max=35.0, prob=1.0, border_mode='replicate', bev_grid=_base_.bev_grid),
    dict(type='Resize3D', scale=_base_.input_size, keep_ratio=False),
    dict(type='PackBEVSegInputs'),
]
test_dataloader = dict(dataset=dict(pipeline=test_pipeline))
