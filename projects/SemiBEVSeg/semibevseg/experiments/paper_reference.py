"""The paper's component ablation (Zhu et al., ICRA 2024; ``../shared/reference/paper_results.md``), as data.

nuScenes, PON with a ResNet-50 FPN, mIoU (%) on the PON validation split; one row per set of components a
model trains with: ``L_sup`` (supervised Dice), ``L_sc`` (segmentation consistency), ``L_fc`` (BEV-feature
consistency), ``CR`` (conjoint rotation). The protocol's report puts each of its methods beside the row it
reproduces, so that the paper's ordering can be read against this project's.
"""
from typing import Dict, Tuple

COMPONENTS: Tuple[str, ...] = ('L_sup', 'L_sc', 'L_fc', 'CR')

PAPER_COMPONENT_ABLATION: Dict[Tuple[str, ...], Dict[float, float]] = {
    ('L_sup', ): {
        0.05: 14.8,
        0.1: 17.3,
        0.2: 19.5,
        0.4: 22.3
    },
    ('L_sup', 'L_sc'): {
        0.05: 15.4,
        0.1: 17.8,
        0.2: 20.3,
        0.4: 22.6
    },
    ('L_sup', 'L_sc', 'L_fc'): {
        0.05: 15.5,
        0.1: 17.9,
        0.2: 20.5,
        0.4: 22.3
    },
    ('L_sup', 'CR'): {
        0.05: 17.5,
        0.1: 19.2,
        0.2: 21.1,
        0.4: 22.8
    },
    ('L_sup', 'L_sc', 'CR'): {
        0.05: 18.1,
        0.1: 20.1,
        0.2: 21.4,
        0.4: 23.3
    },
    ('L_sup', 'L_sc', 'L_fc', 'CR'): {
        0.05: 18.1,
        0.1: 20.1,
        0.2: 21.9,
        0.4: 23.5
    },
}
