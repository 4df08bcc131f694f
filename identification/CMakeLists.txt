# piezotune::identification (Ceres) - see issue 3
