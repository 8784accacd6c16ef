# Networks and learner core (libtorch): see learner/README.md.
