# @package _global_
# Table 1 is the base (conf/config.yaml). +exp=table1 runs no scenario: it validates and prints
# the resolved parameters and writes them to results/table1/params.json.
experiment:
  name: table1
