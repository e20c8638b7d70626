# demo-building: one floor of about 60 x 40 m with steel columns, rebar, a
# server room and an elevator shaft (the simulator, issue #4, adds the
# sources and routes). The site block is read by `magmap demo`.
site:
  name: demo-building
  origin: {lat_deg: 46.51910, lon_deg: 6.56680, height_m: 400.0}   # EPFL, Lausanne
  date: 2026-06-01
