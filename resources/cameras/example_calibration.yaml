%YAML 1.2
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 812.39999999999998, 0., 318.60000000000002, 0.,
       810.89999999999998, 243.19999999999999, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -0.112, 0.086999999999999994, 0.00040000000000000002,
       -0.00069999999999999999, 0. ]
