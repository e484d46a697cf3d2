name: no_reprojection
group: extra
reprojection: false
