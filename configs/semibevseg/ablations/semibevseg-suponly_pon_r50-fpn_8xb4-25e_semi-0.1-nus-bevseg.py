# Sup-only inside the semi framework: no consistency, no conjoint rotation; the same labeled
# batches as the method, the teacher an EMA of the supervised student: the sc-fc ablation at 10 % labels
# (./semibevseg-sc-fc_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py, the method with ConjointRotation off)
# without its consistency terms.
_base_ = ['./semibevseg-sc-fc_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py', '../../_base_/models/semi-sup-only.py']

model = _base_.sup_only
