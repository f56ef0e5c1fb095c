# alpha_max sensitivity: conjoint rotation with |alpha| <= 45 deg (the method: 35 deg). The sweep
# 15 / 25 / 35 / 45 / 55 deg at 20 % labels; 35 is semibevseg_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py
# itself. Otherwise the method without its ratio (../../_base_/semibevseg_pon_r50-fpn_8xb4-25e.py).
_base_ = ['../../_base_/semibevseg_pon_r50-fpn_8xb4-25e.py']

conjoint_rotation = dict(_base_.conjoint_rotation, alpha_max=45.0)
train_pipeline = [_base_.load_image, _base_.load_label, conjoint_rotation, _base_.resize, _base_.pack_inputs]
labeled_dataset = dict(_base_.labeled_dataset, pipeline=train_pipeline)
unlabeled_dataset = dict(_base_.unlabeled_dataset, pipeline=train_pipeline)
