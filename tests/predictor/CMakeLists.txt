# Tests of predictor/.
