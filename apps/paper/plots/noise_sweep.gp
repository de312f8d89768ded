# Mean RMSE of the controlled output against the gain K, one series per
# noise level (the paper's Figs. 7 and 8).
# CSV: sigma_d,gain,trials,failures,rmse_mean,rmse_se.
array sigma_key[@SERIES@] = [@SIGMA_KEYS@]
array sigma_value[@SERIES@] = [@SIGMA_VALUES@]
array sigma_title[@SERIES@] = [@SIGMA_TITLES@]
low(m, s) = (m - s > 0 ? m - s : m / 10)
set logscale y
set format y "10^{%L}"
set grid lc rgb "#dddddd"
set xrange [@K_MIN@ - 0.05:@K_MAX@ + 0.05]
set xtics 0.25
set mxtics 5
set xlabel "K"
set ylabel "mean RMSE of @OUTPUT@ − @OUTPUT@_{des} (iterations @RMSE_BEGIN@–@RMSE_END@)"
set key outside right top title @KEY_TITLE@
set title @TITLE@ . "\n" . sprintf("{/*0.85 failed trials (excluded from the means): %d of %d in all, %d of %d with |K| ≤ %s}", \
    @FAILED@, @RUNS@, @FAILED_IN_BAND@, @RUNS_IN_BAND@, "@BAND@")
set yrange [@RMSE_FLOOR@:*]
plot for [i=1:|sigma_key|] datafile using 2:(strcol(1) eq sigma_key[i] ? $5 : 1/0): \
         (strcol(1) eq sigma_key[i] ? low($5, $6) : 1/0):(strcol(1) eq sigma_key[i] ? $5 + $6 : 1/0) \
         with yerrorbars pt 0 lw 1.2 lc rgb colour[(i - 1) % 10 + 1] notitle, \
     for [i=1:|sigma_key|] datafile using 2:(strcol(1) eq sigma_key[i] ? $5 : 1/0) \
         with linespoints pt 7 ps 0.8 lw 1.5 lc rgb colour[(i - 1) % 10 + 1] title sigma_title[i], \
     for [i=1:|sigma_key|] sigma_value[i] with lines dt 2 lw 1 lc rgb colour[(i - 1) % 10 + 1] notitle
