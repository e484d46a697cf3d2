name: no_pair_depth
group: extra
pair_depth: false
