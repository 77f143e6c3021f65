# Reference values for tests/markovtest/test_homogeneity.py.
#
# R 4.2 with Debian's r-cran-markovchain (0.9.1, for the sales data) and the
# verifyHomogeneity() of markovchain 0.11.1 (R/statisticalTests.R of
# spedygiorgio/markovchain: the Anderson-Goodman test, df sum_c (r_c - 1)(s_c - 1);
# 0.9.1's own verifyHomogeneity tests the joint (from, to) frequencies instead, with df
# (S - 1)(m^2 - 1), a different hypothesis). The 0.11.1 function is not shipped here: point
# VH011 at a file defining verifyHomogeneity(inputList, method, ...) with its code (and
# `.asHtest <- function(result, method, name) result`).
#
#   apt-get install r-cran-markovchain
#   VH011=/path/to/vh011.R Rscript homogeneity_reference.R /path/to/heartsteps.csv
#
# Writes homogeneity_sales.csv (the five sequences, long format) and
# homogeneity_reference.csv. Transition counts of HeartSteps are made here from the
# decision index (a transition needs two observed states at consecutive decision points),
# independently of markovtest.
suppressMessages(library(markovchain))
source(Sys.getenv("VH011"))
args <- commandArgs(trailingOnly = TRUE)
data(sales)
sales_long <- do.call(rbind, lapply(colnames(sales), function(a)
  data.frame(arm = a, time = seq_len(nrow(sales)) - 1L, x = as.character(sales[, a]))))
write.csv(sales_long, "homogeneity_sales.csv", row.names = FALSE)
hs <- read.csv(args[1])
hs$s <- ifelse(is.na(hs$jbsteps30), NA, as.integer(hs$jbsteps30 >= 100))
counts_of <- function(rows) {
  x <- rep(NA_integer_, max(hs$decision.index) + 1L)
  x[rows$decision.index + 1L] <- rows$s
  from <- x[-length(x)]; to <- x[-1]; ok <- !is.na(from) & !is.na(to)
  m <- table(factor(from[ok], levels = 0:1), factor(to[ok], levels = 0:1))
  matrix(as.numeric(m), 2, 2, dimnames = list(c("0", "1"), c("0", "1")))
}
per_user <- lapply(split(hs, hs$user.index), counts_of)
users <- as.integer(names(per_user))
by_mod3 <- lapply(split(per_user, users %% 3), function(ms) Reduce("+", ms))
cases <- list(
  sales = lapply(colnames(sales), function(a) as.character(sales[, a])),
  heartsteps_users = per_user,
  heartsteps_mod3 = by_mod3
)
rows <- list()
for (name in names(cases)) {
  for (m in c("G", "Pearson")) {
    r <- verifyHomogeneity(cases[[name]], method = m, verbose = FALSE)
    rows[[length(rows) + 1]] <- data.frame(case = name, method = m,
      groups = length(cases[[name]]), statistic = sprintf("%.12g", r$statistic),
      dof = r$dof, p_value = sprintf("%.12g", r$p.value))
  }
}
out <- do.call(rbind, rows)
write.csv(out, "homogeneity_reference.csv", row.names = FALSE, quote = FALSE)
print(out)
