# Tests of learner/.
