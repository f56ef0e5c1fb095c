# Protocol method "sup-only-cr" at 10 % labels: sup-only plus conjoint rotation on the labeled images (the
# Semi-BEVseg setting: |alpha| <= 35 deg with p 0.5, replicate border, before the resize as in the method's
# config), so the component ablation can separate the augmentation from the unlabeled data.
_base_ = ['./sup-only_pon_r18-fpn_1xb2-protocol_sup-0.1-synthetic-3way.py']

train_pipeline = [
    dict(type='LoadBEVImage'),
    dict(type='LoadBEVLabel', bev_grid=_base_.bev_grid),
    dict(type='ConjointRotation', alpha_max=35.0, prob=0.5, border_mode='replicate', bev_grid=_base_.bev_grid),
    dict(type='Resize3D', scale=_base_.input_size, keep_ratio=False),
    dict(type='PackBEVSegInputs'),
]
train_dataloader = dict(dataset=dict(pipeline=train_pipeline))
