# Component ablation: L_sc + L_fc, no conjoint rotation: the method without its ratio
# (../../_base_/semibevseg_pon_r50-fpn_8xb4-25e.py) with ConjointRotation off. Also the base of the
# ablations that replace conjoint rotation (sc, aug-bevflip, aug-bevrotate; fc and suponly at 10 %).
_base_ = ['../../_base_/semibevseg_pon_r50-fpn_8xb4-25e.py']

# ConjointRotation with prob 0 returns every sample untouched (no warp).
conjoint_rotation = dict(_base_.conjoint_rotation, prob=0.0)
train_pipeline = [_base_.load_image, _base_.load_label, conjoint_rotation, _base_.resize, _base_.pack_inputs]
labeled_dataset = dict(_base_.labeled_dataset, pipeline=train_pipeline)
unlabeled_dataset = dict(_base_.unlabeled_dataset, pipeline=train_pipeline)
