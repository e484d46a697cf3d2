# @package _global_
# Ours without its extra 'person_evidence': the paper's person-person centroid pull is back.
ablation: {name: no_person_evidence, group: extra}
method:
  extras: {person_evidence: {enabled: false}}
