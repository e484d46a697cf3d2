name: no_occ_sil
occ_sil: false
