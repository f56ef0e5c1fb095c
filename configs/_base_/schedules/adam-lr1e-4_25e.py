# Semi-BEVseg's supervised schedule of the fully supervised run as one file: the optimisation of
# adam-lr1e-4.py for the 25 epochs of label-ratio-1.0_25e.py. The project's configs compose the two parts
# themselves (a method fragment takes the optimisation, a label ratio's fragment the length).
_base_ = ['./adam-lr1e-4.py', './label-ratio-1.0_25e.py']
