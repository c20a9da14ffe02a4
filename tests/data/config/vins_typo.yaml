%YAML:1.0
# A VINS-level key misspelt: loaded, with a "did you mean" warning.
F_treshold: 2.0
max_cnt: 120
