# Predictor (GP, baselines, HPN): see predictor/README.md.
