# Reference values for tests/markovtest/test_r_reference.py.
#
# R 4.2 with Debian's r-cran-markovchain (0.9.1, for the data sets) and the
# verifyMarkovProperty() of markovchain 0.11 (R/zz_verifyMarkovProperty.R of
# spedygiorgio/markovchain; 0.9.1's own function computes a different statistic),
# methods "G" and "Pearson". The 0.11 function is not shipped here: point VMP011 at a
# file defining verifyMarkovProperty011(sequence, method) with its G/Pearson code.
#
#   apt-get install r-cran-markovchain
#   VMP011=/path/to/vmp011.R Rscript markovchain_reference.R /path/to/heartsteps.csv
#
# Writes one CSV per sequence (column "x") and markovchain_reference.csv.
suppressMessages(library(markovchain))
source(Sys.getenv("VMP011"))
args <- commandArgs(trailingOnly = TRUE)
data(rain); data(preproglucacon); data(sales)
hs <- read.csv(args[1])
# HeartSteps participant 8: its longest run of decision points with observed steps,
# binarised at 100 steps (1 = at least 100 steps in the 30 minutes after the point).
u <- hs[hs$user.index == 8, "jbsteps30"]
ok <- !is.na(u); runs <- rle(ok); ends <- cumsum(runs$lengths)
best <- which.max(ifelse(runs$values, runs$lengths, 0))
u <- u[(ends[best] - runs$lengths[best] + 1):ends[best]]
seqs <- list(
  rain = rain$rain,
  preproglucacon = as.character(preproglucacon$preproglucacon),
  sales_A = sales[, "A"],
  heartsteps_user8 = as.character(as.integer(u >= 100))
)
rows <- list()
for (name in names(seqs)) {
  x <- seqs[[name]]
  write.csv(data.frame(x = x), paste0(name, ".csv"), row.names = FALSE)
  for (m in c("G", "Pearson")) {
    r <- verifyMarkovProperty011(x, method = m)
    rows[[length(rows) + 1]] <- data.frame(dataset = name, method = m, n = length(x),
      statistic = sprintf("%.12g", r$statistic), dof = r$dof,
      p_value = sprintf("%.12g", r$p.value))
  }
}
out <- do.call(rbind, rows)
write.csv(out, "markovchain_reference.csv", row.names = FALSE, quote = FALSE)
print(out)
