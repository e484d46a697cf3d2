# Eq. 12 dropped: objects fitted on the occluded mask with a plain masked L2 (no
# inpainting, no eta, no edge term); the joint silhouette term stays, without eta.
name: no_occ_sil
group: paper
occ_sil: false
