"""What a person reads or looks at: text and JSON reports, plots, the paper's figures,
animations. Nothing here computes physics; everything is drawn from results of the layers
below.
"""
