# Flags the stages multiply into the method's weights (recon.config.ablated_weights);
# each other option switches one family off.
name: full
collision: true
depth: true
interaction: true
occ_sil: true
