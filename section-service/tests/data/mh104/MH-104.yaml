# MH-104 blade section (Chen, Yu & Capellaro 2010, station ST1) as a windIO v1 blade of constant
# section; written by make_mh104.py from the data of GXBeam.jl's section tests (MIT). See README.md.
components:
  blade:
    outer_shape_bem:
      airfoil_position: {grid: [0.0, 1.0], labels: [MH104, MH104]}
      chord: {grid: [0.0, 1.0], values: [1.9, 1.9]}
      twist: {grid: [0.0, 1.0], values: [0.0, 0.0]}
      pitch_axis: {grid: [0.0, 1.0], values: [0.25, 0.25]}
      reference_axis:
        x: {grid: [0.0, 1.0], values: [0.0, 0.0]}
        y: {grid: [0.0, 1.0], values: [0.0, 0.0]}
        z: {grid: [0.0, 1.0], values: [0.0, 1.0]}
    internal_structure_2d_fem:
      webs:
        - name: web_front
          start_nd_arc: {grid: [0.0, 1.0], values: [0.41818060063676954, 0.41818060063676954]}
          end_nd_arc: {grid: [0.0, 1.0], values: [0.5843500826933784, 0.5843500826933784]}
        - name: web_rear
          start_nd_arc: {grid: [0.0, 1.0], values: [0.2465818955821168, 0.2465818955821168]}
          end_nd_arc: {grid: [0.0, 1.0], values: [0.7551573066723649, 0.7551573066723649]}
      layers:
        - name: gelcoat
          material: gelcoat
          thickness: {grid: [0.0, 1.0], values: [0.000381, 0.000381]}
          n_plies: {grid: [0.0, 1.0], values: [1.0, 1.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.0, 0.0]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.0, 0.0]}
          end_nd_arc: {grid: [0.0, 1.0], values: [1.0, 1.0]}
        - name: nexus
          material: nexus
          thickness: {grid: [0.0, 1.0], values: [0.00051, 0.00051]}
          n_plies: {grid: [0.0, 1.0], values: [1.0, 1.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.0, 0.0]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.0, 0.0]}
          end_nd_arc: {grid: [0.0, 1.0], values: [1.0, 1.0]}
        - name: double_le_ss
          material: double
          thickness: {grid: [0.0, 1.0], values: [0.00954, 0.00954]}
          n_plies: {grid: [0.0, 1.0], values: [18.0, 18.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.3490658503988659, 0.3490658503988659]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.49927172221896166, 0.49927172221896166]}
          end_nd_arc: {fixed: LE}
        - name: double_le_ps
          material: double
          thickness: {grid: [0.0, 1.0], values: [0.00954, 0.00954]}
          n_plies: {grid: [0.0, 1.0], values: [18.0, 18.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [-0.3490658503988659, -0.3490658503988659]}
          start_nd_arc: {fixed: LE}
          end_nd_arc: {grid: [0.0, 1.0], values: [0.5093684334160351, 0.5093684334160351]}
        - name: double_nose_ss
          material: double
          thickness: {grid: [0.0, 1.0], values: [0.01749, 0.01749]}
          n_plies: {grid: [0.0, 1.0], values: [33.0, 33.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.3490658503988659, 0.3490658503988659]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.4359062303691804, 0.4359062303691804]}
          end_nd_arc: {grid: [0.0, 1.0], values: [0.49927172221896166, 0.49927172221896166]}
        - name: double_nose_ps
          material: double
          thickness: {grid: [0.0, 1.0], values: [0.01749, 0.01749]}
          n_plies: {grid: [0.0, 1.0], values: [33.0, 33.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [-0.3490658503988659, -0.3490658503988659]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.5093684334160351, 0.5093684334160351]}
          end_nd_arc: {grid: [0.0, 1.0], values: [0.566980107339643, 0.566980107339643]}
        - name: double_outer_ss
          material: double
          thickness: {grid: [0.0, 1.0], values: [0.009009999999999999, 0.009009999999999999]}
          n_plies: {grid: [0.0, 1.0], values: [17.0, 17.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.3490658503988659, 0.3490658503988659]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.0, 0.0]}
          end_nd_arc: {grid: [0.0, 1.0], values: [0.4359062303691804, 0.4359062303691804]}
        - name: double_outer_ps
          material: double
          thickness: {grid: [0.0, 1.0], values: [0.009009999999999999, 0.009009999999999999]}
          n_plies: {grid: [0.0, 1.0], values: [17.0, 17.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [-0.3490658503988659, -0.3490658503988659]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.566980107339643, 0.566980107339643]}
          end_nd_arc: {grid: [0.0, 1.0], values: [1.0, 1.0]}
        - name: balsa_te
          material: balsa
          thickness: {grid: [0.0, 1.0], values: [0.003125, 0.003125]}
          n_plies: {grid: [0.0, 1.0], values: [1.0, 1.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.0, 0.0]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.7730379100136647, 0.7730379100136647]}
          end_nd_arc: {grid: [0.0, 1.0], values: [0.22852218820874579, 0.22852218820874579]}
        - name: double_inner_te_ss
          material: double
          thickness: {grid: [0.0, 1.0], values: [0.00848, 0.00848]}
          n_plies: {grid: [0.0, 1.0], values: [16.0, 16.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.0, 0.0]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.0, 0.0]}
          end_nd_arc: {grid: [0.0, 1.0], values: [0.22852218820874579, 0.22852218820874579]}
        - name: double_inner_te_ps
          material: double
          thickness: {grid: [0.0, 1.0], values: [0.00848, 0.00848]}
          n_plies: {grid: [0.0, 1.0], values: [16.0, 16.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.0, 0.0]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.7730379100136647, 0.7730379100136647]}
          end_nd_arc: {grid: [0.0, 1.0], values: [1.0, 1.0]}
        - name: cap_outer_ss
          material: uni
          thickness: {grid: [0.0, 1.0], values: [0.020139999999999998, 0.020139999999999998]}
          n_plies: {grid: [0.0, 1.0], values: [38.0, 38.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.5235987755982988, 0.5235987755982988]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.22852218820874579, 0.22852218820874579]}
          end_nd_arc: {grid: [0.0, 1.0], values: [0.4359062303691804, 0.4359062303691804]}
        - name: cap_outer_ps
          material: uni
          thickness: {grid: [0.0, 1.0], values: [0.020139999999999998, 0.020139999999999998]}
          n_plies: {grid: [0.0, 1.0], values: [38.0, 38.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [-0.5235987755982988, -0.5235987755982988]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.566980107339643, 0.566980107339643]}
          end_nd_arc: {grid: [0.0, 1.0], values: [0.7730379100136647, 0.7730379100136647]}
        - name: balsa_cap_ss
          material: balsa
          thickness: {grid: [0.0, 1.0], values: [0.003125, 0.003125]}
          n_plies: {grid: [0.0, 1.0], values: [1.0, 1.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.0, 0.0]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.22352218820874578, 0.22352218820874578]}
          end_nd_arc: {grid: [0.0, 1.0], values: [0.4409062303691804, 0.4409062303691804]}
        - name: balsa_cap_ps
          material: balsa
          thickness: {grid: [0.0, 1.0], values: [0.003125, 0.003125]}
          n_plies: {grid: [0.0, 1.0], values: [1.0, 1.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.0, 0.0]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.561980107339643, 0.561980107339643]}
          end_nd_arc: {grid: [0.0, 1.0], values: [0.7780379100136647, 0.7780379100136647]}
        - name: cap_inner_ss
          material: uni
          thickness: {grid: [0.0, 1.0], values: [0.01961, 0.01961]}
          n_plies: {grid: [0.0, 1.0], values: [37.0, 37.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.5235987755982988, 0.5235987755982988]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.22852218820874579, 0.22852218820874579]}
          end_nd_arc: {grid: [0.0, 1.0], values: [0.4359062303691804, 0.4359062303691804]}
        - name: cap_inner_ps
          material: uni
          thickness: {grid: [0.0, 1.0], values: [0.01961, 0.01961]}
          n_plies: {grid: [0.0, 1.0], values: [37.0, 37.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [-0.5235987755982988, -0.5235987755982988]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.566980107339643, 0.566980107339643]}
          end_nd_arc: {grid: [0.0, 1.0], values: [0.7730379100136647, 0.7730379100136647]}
        - name: double_inner_ss
          material: double
          thickness: {grid: [0.0, 1.0], values: [0.00848, 0.00848]}
          n_plies: {grid: [0.0, 1.0], values: [16.0, 16.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.3490658503988659, 0.3490658503988659]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.22852218820874579, 0.22852218820874579]}
          end_nd_arc: {grid: [0.0, 1.0], values: [0.4359062303691804, 0.4359062303691804]}
        - name: double_inner_ps
          material: double
          thickness: {grid: [0.0, 1.0], values: [0.00848, 0.00848]}
          n_plies: {grid: [0.0, 1.0], values: [16.0, 16.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [-0.3490658503988659, -0.3490658503988659]}
          start_nd_arc: {grid: [0.0, 1.0], values: [0.566980107339643, 0.566980107339643]}
          end_nd_arc: {grid: [0.0, 1.0], values: [0.7730379100136647, 0.7730379100136647]}
        - name: web_front_0
          material: uni
          web: web_front
          thickness: {grid: [0.0, 1.0], values: [0.020139999999999998, 0.020139999999999998]}
          n_plies: {grid: [0.0, 1.0], values: [38.0, 38.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.0, 0.0]}
        - name: web_front_1
          material: balsa
          web: web_front
          thickness: {grid: [0.0, 1.0], values: [0.003125, 0.003125]}
          n_plies: {grid: [0.0, 1.0], values: [1.0, 1.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.0, 0.0]}
        - name: web_front_2
          material: uni
          web: web_front
          thickness: {grid: [0.0, 1.0], values: [0.020139999999999998, 0.020139999999999998]}
          n_plies: {grid: [0.0, 1.0], values: [38.0, 38.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.0, 0.0]}
        - name: web_rear_0
          material: uni
          web: web_rear
          thickness: {grid: [0.0, 1.0], values: [0.020139999999999998, 0.020139999999999998]}
          n_plies: {grid: [0.0, 1.0], values: [38.0, 38.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.0, 0.0]}
        - name: web_rear_1
          material: balsa
          web: web_rear
          thickness: {grid: [0.0, 1.0], values: [0.003125, 0.003125]}
          n_plies: {grid: [0.0, 1.0], values: [1.0, 1.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.0, 0.0]}
        - name: web_rear_2
          material: uni
          web: web_rear
          thickness: {grid: [0.0, 1.0], values: [0.020139999999999998, 0.020139999999999998]}
          n_plies: {grid: [0.0, 1.0], values: [38.0, 38.0]}
          fiber_orientation: {grid: [0.0, 1.0], values: [0.0, 0.0]}
airfoils:
  - name: MH104
    coordinates:
      x: [1.00000000, 0.99619582, 0.98515158, 0.96764209, 0.94421447, 0.91510964, 0.88074158, 0.84177999, 0.79894110, 0.75297076, 0.70461763, 0.65461515, 0.60366461, 0.55242353, 0.50149950, 0.45144530, 0.40276150, 0.35589801, 0.31131449, 0.26917194, 0.22927064, 0.19167283, 0.15672257, 0.12469599, 0.09585870, 0.07046974, 0.04874337, 0.03081405, 0.01681379, 0.00687971, 0.00143518, 0.00053606, 0.00006572, 0.00001249, 0.00023032, 0.00079945, 0.00170287, 0.00354717, 0.00592084, 0.01810144, 0.03471169, 0.05589286, 0.08132751, 0.11073805, 0.14391397, 0.18067874, 0.22089879, 0.26433734, 0.31062190, 0.35933893, 0.40999990, 0.46204424, 0.51483073, 0.56767889, 0.61998250, 0.67114514, 0.72054815, 0.76758733, 0.81168064, 0.85227225, 0.88883823, 0.92088961, 0.94797259, 0.96977487, 0.98607009, 0.99640466, 1.00000000]
      y: [0.00000000, 0.00017047, 0.00100213, 0.00285474, 0.00556001, 0.00906779, 0.01357364, 0.01916802, 0.02580144, 0.03334313, 0.04158593, 0.05026338, 0.05906756, 0.06766426, 0.07571157, 0.08287416, 0.08882939, 0.09329359, 0.09592864, 0.09626763, 0.09424396, 0.09023579, 0.08451656, 0.07727756, 0.06875796, 0.05918984, 0.04880096, 0.03786904, 0.02676332, 0.01592385, 0.00647946, 0.00370956, 0.00112514, -0.00046881, -0.00191488, -0.00329201, -0.00470585, -0.00688469, -0.00912202, -0.01720842, -0.02488211, -0.03226730, -0.03908459, -0.04503763, -0.04986836, -0.05338180, -0.05551392, -0.05636585, -0.05605816, -0.05472399, -0.05254383, -0.04969990, -0.04637175, -0.04264894, -0.03859653, -0.03433153, -0.02996944, -0.02560890, -0.02134397, -0.01726049, -0.01343567, -0.00993849, -0.00679919, -0.00402321, -0.00180118, -0.00044469, 0.00000000]
materials:
  - name: uni
    orth: 1
    rho: 1860.0
    E: [37000000000.0, 9000000000.0, 9000000000.0]
    G: [4000000000.0, 4000000000.0, 4000000000.0]
    nu: [0.28, 0.28, 0.28]
  - name: double
    orth: 1
    rho: 1830.0
    E: [10300000000.0, 10300000000.0, 10300000000.0]
    G: [8000000000.0, 8000000000.0, 8000000000.0]
    nu: [0.3, 0.3, 0.3]
  - name: gelcoat
    orth: 1
    rho: 1830.0
    E: [10.0, 10.0, 10.0]
    G: [1.0, 1.0, 1.0]
    nu: [0.3, 0.3, 0.3]
  - name: nexus
    orth: 1
    rho: 1664.0
    E: [10300000000.0, 10300000000.0, 10300000000.0]
    G: [8000000000.0, 8000000000.0, 8000000000.0]
    nu: [0.3, 0.3, 0.3]
  - name: balsa
    orth: 1
    rho: 128.0
    E: [10000000.0, 10000000.0, 10000000.0]
    G: [200000.0, 200000.0, 200000.0]
    nu: [0.3, 0.3, 0.3]
