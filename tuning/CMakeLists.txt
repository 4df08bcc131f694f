# piezotune::tuning (NLopt) - see issue 4
