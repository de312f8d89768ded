# One-step prediction RMSE on M_test points against M_train, one series per
# noise level, and the selected ridge parameter alpha (the paper's Fig. 3).
# fig3.csv: sigma_d,m_train,trials,rmse_mean,rmse_se,alpha_mean,alpha_se.
# sigma_key: the CSV text of each level's sigma_d cell; rows are selected by
# comparing that text, so no floating-point equality is involved.
array sigma_key[@SERIES@] = [@SIGMA_KEYS@]
array sigma_value[@SERIES@] = [@SIGMA_VALUES@]
array rmse_title[@SERIES@] = [@RMSE_TITLES@]
array alpha_title[@SERIES@] = [@ALPHA_TITLES@]
alpha_panel = @ALPHA_PANEL@
# On the log axis an error bar longer than its mean is drawn down to a tenth
# of the mean.
low(m, s) = (m - s > 0 ? m - s : m / 10)
positive(v) = (v > 0 ? v : 1/0)
set logscale y
set format y "10^{%L}"
set grid lc rgb "#dddddd"
set xrange [@M_MIN@ - 0.5:@M_MAX@ + 0.5]
set xtics @M_TICS@
set key outside right top title "noise level"
# Fixed margins, so both panels have the same width whatever the key.
set lmargin 12
set rmargin 30
if (alpha_panel) { set multiplot layout 2,1 }
set yrange [@RMSE_FLOOR@:*]
set ylabel "RMSE"
set xlabel "M_{train}"
set title "One-step prediction RMSE on M_{test} = @M_TEST@ (mean ± s.e.; dashed: σ_d)"
plot for [i=1:|sigma_key|] datafile using 2:(strcol(1) eq sigma_key[i] ? $4 : 1/0): \
         (strcol(1) eq sigma_key[i] ? low($4, $5) : 1/0):(strcol(1) eq sigma_key[i] ? $4 + $5 : 1/0) \
         with yerrorbars pt 0 lw 1.2 lc rgb colour[(i - 1) % 10 + 1] notitle, \
     for [i=1:|sigma_key|] datafile using 2:(strcol(1) eq sigma_key[i] ? $4 : 1/0) \
         with linespoints pt 7 ps 0.8 lw 1.5 lc rgb colour[(i - 1) % 10 + 1] title rmse_title[i], \
     for [i=1:|sigma_key|] sigma_value[i] with lines dt 2 lw 1 lc rgb colour[(i - 1) % 10 + 1] notitle
if (alpha_panel) {
  unset key
  set ylabel "optimal α"
  set yrange [@ALPHA_FLOOR@:*]
  set title "Optimal ridge parameter α (mean ± s.e.; α = 0 is off the log axis)"
  plot for [i=1:|sigma_key|] datafile using 2:(strcol(1) eq sigma_key[i] ? positive($6) : 1/0): \
           (strcol(1) eq sigma_key[i] ? low(positive($6), $7) : 1/0): \
           (strcol(1) eq sigma_key[i] ? positive($6) + $7 : 1/0) \
           with yerrorbars pt 0 lw 1.2 lc rgb colour[(i - 1) % 10 + 1] notitle, \
       for [i=1:|sigma_key|] datafile using 2:(strcol(1) eq sigma_key[i] ? positive($6) : 1/0) \
           with linespoints pt 7 ps 0.8 lw 1.5 lc rgb colour[(i - 1) % 10 + 1] title alpha_title[i]
  unset multiplot
}
