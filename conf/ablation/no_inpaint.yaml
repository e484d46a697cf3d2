# Inpainting off: objects fitted on the occluded mask with eta and the edge term kept.
name: no_inpaint
group: paper
inpaint: false
