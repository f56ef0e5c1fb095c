# BEVFormer-style view transformer supervised only on the labeled 0.1 subset (first int(0.1 * 40)
# keyframes of each train scene): the sup-only baseline of the paper's 3D-to-2D rows.
_base_ = ['./pon_bevformer-vt_r50-fpn_8xb4-25e_nus-bevseg.py']

train_dataloader = dict(dataset=dict(ann_file='semibevseg_infos_train_labeled-0.1.json'))
