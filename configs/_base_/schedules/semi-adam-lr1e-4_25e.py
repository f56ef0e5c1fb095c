# Semi-BEVseg's semi-supervised schedule at the 10 % label ratio as one file: the optimisation of
# semi-adam-lr1e-4.py for the 25 unlabeled epochs of label-ratio-0.1_25e.py (4,728 iterations each). The
# project's configs compose the two parts themselves (a method fragment takes the optimisation, a label
# ratio's fragment the length), so that every ratio has the same method.
_base_ = ['./semi-adam-lr1e-4.py', './label-ratio-0.1_25e.py']
