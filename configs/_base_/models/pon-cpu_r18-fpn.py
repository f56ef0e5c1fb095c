# The CPU-sized PON for the synthetic world: pon_r50-fpn.py with a ResNet-18, a half-width (128-channel) FPN,
# a quarter-width (32-channel) decoder, random initialisation (no ImageNet weights offline) and Dice + a
# class-weighted BCE. Not pon_r18-fpn (configs/pon/pon_r18-fpn_8xb4-25e_nus-bevseg.py: ImageNet ResNet-18,
# 256-channel FPN, the paper's decoder and loss). A delta on that model, applied by the configs that list
# this file, so one definition serves the sup-only model and the semi-supervised ones' segmentor:
#     model = _base_.pon_cpu_r18_fpn                      (on pon_r50-fpn.py's model)
#     model = dict(segmentor=_base_.pon_cpu_r18_fpn)      (on a semi-supervised r50 config)
# Sized for a 400 x 300 input: the depth bands follow from its focal length (PON: 630 px at 800 wide).
pon_cpu_r18_fpn = dict(
    backbone=dict(depth=18, bn_checkpoint=None),
    neck=dict(in_channels=[128, 256, 512], out_channels=128),
    view_transformer=dict(in_channels=128, reference_focal_length=315.0),
    decoder=dict(channels=32),
    # From scratch, soft Dice alone pushes classes the network cannot localise yet to p -> 1 everywhere and
    # the saturated sigmoid then stops learning them (drivable_area stayed at "everywhere" for 1,000
    # iterations); a class-weighted BCE alongside keeps the probabilities calibrated. It is BCE with the
    # class_weights list of PON's nuscenes.yml (ClassWeightedBCELoss), not PON's training loss (that is
    # PONOccupancyLoss: weights sqrt(1 / prior) and 0.001 x a prior term on invalid cells); kept so the CPU
    # runs stay comparable with the ones already reported.
    head=dict(
        in_channels=64,
        class_priors='nuscenes',
        loss=[dict(type='BEVDiceLoss', use_valid_mask=True),
              dict(type='ClassWeightedBCELoss')]))
