# @package _global_
# The method as its file says: nothing switched off. Every other file here is a delta on the
# method config that switches one component off; `ablation.group` names its report block:
# paper (a component of the paper) or extra (an extra of ours, conf/method/ours.yaml).
ablation: {name: full, group: none}
