name: no_occluder_order
group: extra
occluder_order: false
