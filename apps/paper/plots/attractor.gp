# The attractor, its fixed points, a periodic orbit and the plant's sampling
# region (the paper's Fig. 2). fig2.csv: set,index,x,y.
set xlabel @X_LABEL@
set ylabel @Y_LABEL@
set xrange [@X_MIN@:@X_MAX@]
set yrange [@Y_MIN@:@Y_MAX@]
set key bottom right box opaque
set style textbox opaque noborder margins 1,1
set grid lc rgb "#dddddd"
# Each "for [i=1:n]" with n = 0 leaves out a set the run did not produce.
plot for [i=1:@HAS_REGION@] datafile using 3:(strcol(1) eq "@REGION_SET@" ? $4 : 1/0) \
         with lines dt 2 lw 2 lc rgb "black" title @REGION_TITLE@, \
     for [i=1:@HAS_ATTRACTOR@] datafile using 3:(strcol(1) eq "@ATTRACTOR_SET@" ? $4 : 1/0) \
         with points pt 2 ps 0.8 lc rgb colour[1] title @ATTRACTOR_TITLE@, \
     for [i=1:@HAS_FIXED@] datafile using 3:(strcol(1) eq "@FIXED_SET@" ? $4 : 1/0) \
         with points pt 5 ps 2 lc rgb colour[2] title @FIXED_TITLE@, \
     for [i=1:@HAS_FIXED@] datafile using 3:(strcol(1) eq "@FIXED_SET@" ? $4 : 1/0):(sprintf("P_{U%d}", $2)) \
         with labels boxed offset char 2.2,1.1 font ",16" notitle, \
     for [i=1:@HAS_ORBIT@] datafile using 3:(strcol(1) eq "@ORBIT_SET@" ? $4 : 1/0) \
         with points pt 7 ps 2 lc rgb colour[4] title @ORBIT_TITLE@, \
     for [i=1:@HAS_ORBIT@] datafile using 3:(strcol(1) eq "@ORBIT_SET@" ? $4 : 1/0):(sprintf("P_{%d}", $2)) \
         with labels boxed offset char 1.6,1.1 font ",16" notitle
