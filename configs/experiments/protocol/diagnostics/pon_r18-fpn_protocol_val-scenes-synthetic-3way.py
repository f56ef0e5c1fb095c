# Diagnostic of the protocol (issue 17, what conjoint rotation teaches): test a protocol checkpoint of sup-only
# or sup-only + CR (one model, one config) on all 720 images of the 3 validation scenes, as they are. Its
# child (..._val-scenes-rotated-...) tests the same images yawed as conjoint rotation yaws the training images;
# the two together say whether a model with CR is more robust to yaw than one without. No test scene is used.
#     python tools/test.py <this config> results/protocol/sup-only-cr_0.1_seed0/iter_3200.pth \
#         --work-dir work_dirs/diagnostics/sup-only-cr_0.1_seed0_val-scenes
_base_ = ['../sup-only_pon_r18-fpn_1xb2-protocol_sup-0.1-synthetic-3way.py']

test_dataloader = dict(dataset=dict(ann_file='semibevseg_infos_val.json'))
