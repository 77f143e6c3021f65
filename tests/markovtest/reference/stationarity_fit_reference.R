# Reference values for tests/markovtest/test_r_stationarity.py.
#
# R 4.2.2 with Debian's r-cran-markovchain 0.9.1, its own assessStationarity() and
# verifyEmpiricalToTheoretical() (R/statisticalTests.R of spedygiorgio/markovchain).
# What those two functions compute in 0.9.1:
#   assessStationarity(sequence, nblocks): a transition j -> j+1 (1-based j) belongs to
#     block ceiling(j / (n / nblocks)), the block of its *source*; for every state i the
#     block x next-state count table is row-normalised (an empty row becomes uniform) and
#     chisq.test() is run on those *proportions* (Yates-corrected when the table is 2 x 2);
#     the statistic is the sum over states, df k (nblocks - 1)(k - 1). This is not the
#     Anderson-Goodman statistic on counts: the test compares markovtest's per-block
#     transition tables (with by= periods set to R's blocks) through R's formula.
#   verifyEmpiricalToTheoretical(data, object): G2 = 2 sum n_ij log(n_ij / (f_i p_ij))
#     with f_i the *column* sum of the transition count matrix (transitions into i, not
#     out of i) and df k (k - 1) - (zeros of the chain); data must be a numeric vector and
#     the zero pattern of data and chain must agree. The sequences below end in their
#     first state, so that into- and out-counts agree and the statistic is the
#     Anderson-Goodman one markovtest computes.
#
#   apt-get install r-cran-markovchain
#   Rscript stationarity_fit_reference.R   (in this folder: reads rain.csv,
#                                           preproglucacon.csv, heartsteps_user8.csv)
#
# Writes stationarity_reference.csv, gof_reference.csv, gof_sequences.csv (the tested
# sequences, long format) and gof_chains.csv (the chains tested against).
suppressMessages(library(markovchain))
# (sales_A is left out: a next state never seen after some state leaves a zero column,
# and chisq.test returns NaN)
names <- c("rain", "preproglucacon", "heartsteps_user8")
seqs <- lapply(names, function(n) as.character(read.csv(paste0(n, ".csv"),
                                                        colClasses = "character")$x))
names(seqs) <- names
rows <- list()
for (name in names) {
  x <- seqs[[name]]
  k <- length(unique(x))
  for (nb in c(2, 3, 5)) {
    if (k == 2 && nb == 2) next   # 2 x 2 tables: chisq.test's Yates correction
    r <- suppressWarnings(assessStationarity(x, nb, verbose = FALSE))
    rows[[length(rows) + 1]] <- data.frame(dataset = name, nblocks = nb, n = length(x),
      statistic = sprintf("%.12g", r$statistic), df = k * (nb - 1) * (k - 1),
      p_value = sprintf("%.12g", r$p.value))
  }
}
out <- do.call(rbind, rows)
write.csv(out, "stationarity_reference.csv", row.names = FALSE, quote = FALSE)
print(out)

# Goodness of fit: the chain fitted on the first half of each sequence, tested on the
# second half cut at the last occurrence of its first state; plus the Kullback example
# of the markovchain documentation against its theoretical chain.
kullback <- c(0,1,2,2,1,0,0,0,0,0,0,1,2,2,2,1,0,0,1,0,0,0,0,0,0,1,1,
  2,0,0,2,1,1,0,0,0,0,0,0,0,0,0,0,0,0,0,0,1,1,1,1,0,0,0,0,2,1,0,
  0,2,1,0,0,0,0,0,0,1,1,1,2,2,0,0,2,1,1,1,1,2,1,1,1,1,1,1,1,1,1,0,2,
  0,1,1,0,0,0,1,2,2,0,0,0,0,0,0,2,2,2,1,1,1,1,0,1,1,1,1,0,0,2,1,1,
  0,0,0,0,0,2,2,1,1,1,1,1,2,1,2,0,0,0,1,2,2,2,0,0,0,1,1)
cyclic <- function(x) x[seq_len(max(which(x == x[1])))]
mc <- matrix(c(5/8, 1/4, 1/8, 1/4, 1/2, 1/4, 1/4, 3/8, 3/8), byrow = TRUE, nrow = 3,
             dimnames = list(c("0", "1", "2"), c("0", "1", "2")))
cases <- list(kullback = list(x = cyclic(kullback), chain = as(mc, "markovchain")))
for (name in c("rain", "preproglucacon", "heartsteps_user8")) {
  x <- seqs[[name]]
  codes <- match(x, sort(unique(x))) - 1
  half <- floor(length(codes) / 2)
  fit <- markovchainFit(data = as.character(codes[1:half]))$estimate
  cases[[name]] <- list(x = cyclic(codes[(half + 1):length(codes)]), chain = fit)
}
rows <- list(); seq_rows <- list(); chain_rows <- list()
for (name in names(cases)) {
  x <- cases[[name]]$x; chain <- cases[[name]]$chain
  r <- suppressWarnings(verifyEmpiricalToTheoretical(x, chain, verbose = FALSE))
  rows[[length(rows) + 1]] <- data.frame(case = name, n = length(x),
    statistic = sprintf("%.12g", r$statistic), dof = r$dof,
    p_value = sprintf("%.12g", r$pvalue))
  seq_rows[[length(seq_rows) + 1]] <- data.frame(case = name, t = seq_along(x) - 1L, x = x)
  p <- chain@transitionMatrix
  chain_rows[[length(chain_rows) + 1]] <- data.frame(case = name,
    from = rep(rownames(p), times = ncol(p)), to = rep(colnames(p), each = nrow(p)),
    p = sprintf("%.17g", as.vector(p)))
}
out <- do.call(rbind, rows)
write.csv(out, "gof_reference.csv", row.names = FALSE, quote = FALSE)
write.csv(do.call(rbind, seq_rows), "gof_sequences.csv", row.names = FALSE, quote = FALSE)
write.csv(do.call(rbind, chain_rows), "gof_chains.csv", row.names = FALSE, quote = FALSE)
print(out)
