name: no_depth_search
group: extra
depth_search: false
