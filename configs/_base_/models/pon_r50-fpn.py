# PON (Roddick & Cipolla, CVPR 2020): GroupNorm ResNet-50 + FPN P3-P7, dense-transformer pyramid to a
# 64 x 98 x 100 BEV feature (0.5 m), GroupNorm top-down decoder to 196 x 200 (0.25 m), sigmoid multi-label
# head trained with soft Dice. ImageNet weights: torchvision's ResNet-50, downloaded once into torch's hub
# cache ($TORCH_HOME/hub/checkpoints/resnet50-0676ba61.pth, hash-checked); offline, place the file there or
# set model.backbone.bn_checkpoint to a local path or URL.
# PON's ResNet-50 layout: four stages, C3-C5 out (strides 8, 16, 32), the stride in the 3x3 convolutions
# (style 'pytorch'). The backbone below and the frozen-BatchNorm mmdet ResNet of
# configs/pon/pon_r50-frozenbn-fpn_8xb4-25e_nus-bevseg.py share it.
resnet50_layout = dict(depth=50, num_stages=4, out_indices=(1, 2, 3), style='pytorch')
model = dict(
    type='BEVSegmentor',
    data_preprocessor=dict(
        type='Det3DDataPreprocessor',
        mean=[123.675, 116.28, 103.53],
        std=[58.395, 57.12, 57.375],
        bgr_to_rgb=True,
        pad_size_divisor=1),
    backbone=dict(
        resnet50_layout,
        type='GroupNormResNet',
        stem_norm_cfg=dict(type='BN', requires_grad=True),
        norm_cfg=dict(type='ChannelsLastGN', num_groups=16, requires_grad=True),
        norm_eval=False,
        bn_checkpoint='torchvision://resnet50'),
    neck=dict(
        type='mmdet.FPN',
        in_channels=[512, 1024, 2048],
        out_channels=256,
        start_level=0,
        add_extra_convs='on_input',
        relu_before_extra_convs=True,
        num_outs=5),
    view_transformer=dict(
        type='PONViewTransformer',
        in_channels=256,
        out_channels=64,
        strides=(8, 16, 32, 64, 128),
        reference_focal_length=630.0,
        y_range=(-2.0, 4.0),
        num_groups=16,
        bev_grid=dict(x_min=-25.0, x_max=25.0, z_min=1.0, z_max=50.0, resolution=0.25),
        feature_resolution=0.5),
    decoder=dict(
        type='PONTopDownDecoder',
        in_channels=64,
        channels=128,
        num_blocks=(4, 4),
        upsample=(False, True),
        norm_cfg=dict(type='ChannelsLastGN', num_groups=16, requires_grad=True)),
    head=dict(
        type='DiceBEVHead',
        in_channels=256,
        num_classes=14,
        class_priors=None,
        loss=dict(type='BEVDiceLoss', use_valid_mask=True)),
    test_cfg=dict(threshold=0.5),
    # Channels-last convolutions: oneDNN's fast path on the CPU (2x with bfloat16 on AMX, see docs/results.md)
    # and cuDNN's tensor-core layout on GPUs. ChannelsLastGN is nn.GroupNorm with a compiled kernel for
    # bfloat16 channels-last CPU maps (torch's is slow there).
    channels_last=True)
