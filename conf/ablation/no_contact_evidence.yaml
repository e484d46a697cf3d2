# @package _global_
# Ours without its extra 'contact_evidence' (conf/method/ours.yaml says what it does).
ablation: {name: no_contact_evidence, group: extra}
method:
  extras: {contact_evidence: {enabled: false}}
