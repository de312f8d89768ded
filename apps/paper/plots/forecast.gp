# An autonomous forecast against the truth, one panel per predicted
# component, for the first trial (the CSV holds every trial).
# CSV: trial,step,time,<output>,<output>_forecast,...; time from the end of training.
array truth_column[@PANELS@] = [@TRUTH_COLUMNS@]
array forecast_column[@PANELS@] = [@FORECAST_COLUMNS@]
array panel_label[@PANELS@] = [@PANEL_LABELS@]
trial_key = "@TRIAL_KEY@"
set multiplot layout |truth_column|,1 title @TITLE@ font ",15"
set lmargin 12
set rmargin 4
set xrange [0:@TIME_MAX@]
set grid lc rgb "#dddddd"
set format x ""
unset xlabel
set key outside horizontal center top samplen 3 spacing 1 font ",13"
set tmargin 3.5
set bmargin 0.6
do for [p=1:|truth_column|] {
  if (p == 2) { unset key; set tmargin 0.6 }
  if (p == |truth_column|) { set format x "%g"; set xlabel @TIME_LABEL@; set bmargin 3.5 }
  set ylabel panel_label[p]
  t_p = truth_column[p]
  f_p = forecast_column[p]
  plot datafile using 3:(strcol(1) eq trial_key ? column(t_p) : 1/0) \
           with lines lw 2 lc rgb colour[1] title "truth", \
       datafile using 3:(strcol(1) eq trial_key ? column(f_p) : 1/0) \
           with linespoints pt 7 ps 0.5 dt 2 lw 1.5 lc rgb colour[4] title "NG-RC forecast"
}
unset multiplot
